#include "library/library_file.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "common/error.h"
#include "common/file_io.h"
#include "common/limits.h"
#include "common/text.h"
#include "library/library_binary.h"

namespace mp {

namespace libfile {

std::uint32_t crc32(const void* data, size_t size, std::uint32_t crc) {
  // IEEE 802.3 polynomial (as zlib), slicing by 4.
  static const auto tables = [] {
    std::array<std::array<std::uint32_t, 256>, 4> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[0][i] = c;
    }
    for (std::uint32_t i = 0; i < 256; ++i)
      for (int s = 1; s < 4; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFF];
    return t;
  }();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  while (size >= 4) {
    crc ^= static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
           static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
    crc = tables[3][crc & 0xFF] ^ tables[2][(crc >> 8) & 0xFF] ^ tables[1][(crc >> 16) & 0xFF] ^ tables[0][crc >> 24];
    p += 4;
    size -= 4;
  }
  while (size--) crc = tables[0][(crc ^ *p++) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

}  // namespace libfile

namespace {

using libfile::Reader;
using libfile::Writer;

constexpr char kMagic[8] = {'\x89', 'M', 'P', 'L', '\r', '\n', '\x1a', '\n'};
constexpr size_t kHeaderSize = 32;
constexpr size_t kChunkEntrySize = 24;
constexpr std::uint32_t kChunkRequired = 1;  // a reader that does not know the tag must refuse the file
constexpr int kMaxPatchKind = static_cast<int>(PatchKind::Transition);

// Record sizes of format version 1. Later versions may append fields (and
// store the larger size); readers take the fields they know.
constexpr std::uint32_t kPatchFieldsSize = 16;
// Version 2 appends the prop solid (6 x f32) to the patch fields.
constexpr std::uint32_t kPatchFieldsSizeV2 = kPatchFieldsSize + 24;
constexpr std::uint32_t kPortalSize = 28;
constexpr std::uint32_t kConnectionSize = 36;
constexpr std::uint32_t kSampleSize = 16;
// Version 3 appends a fifth table to PTCH: Patch::solids, 6 x f32 each.
constexpr std::uint32_t kSolidSize = 24;
// Version 4 appends two more: sample recipes (2 x i32, 4 x f64) and their
// runs (2 x i32, 5 x f64), and adds the GRND chunk (the ground path).
constexpr std::uint32_t kRecipeSize = 40;
constexpr std::uint32_t kRunSize = 48;

using Tag = std::array<char, 4>;
constexpr Tag kInfo{'I', 'N', 'F', 'O'}, kSkeleton{'S', 'K', 'E', 'L'}, kMotion{'M', 'O', 'T', 'N'},
    kSources{'S', 'R', 'C', 'S'}, kPatch{'P', 'T', 'C', 'H'}, kGround{'G', 'R', 'N', 'D'};

std::string tag_name(const Tag& t) {
  std::string s;
  for (char c : t) s += (c >= 32 && c < 127) ? std::string(1, c) : "\\x" + std::to_string(static_cast<unsigned char>(c));
  return s;
}

struct Chunk {
  Tag tag;
  std::uint32_t flags;
  std::string bytes;
};

// ---- writing -------------------------------------------------------------

std::string skeleton_chunk(const Skeleton& s) {
  Writer w;
  w.u32(static_cast<std::uint32_t>(s.size()));
  for (const Joint& j : s.joints) {
    w.str(j.name);
    w.i32(j.parent);
    for (int k = 0; k < 3; ++k) w.f64(j.offset[k]);
    w.u8(static_cast<std::uint8_t>(j.channels.size()));
    for (Channel c : j.channels) w.u8(static_cast<std::uint8_t>(c));
    w.u8(j.has_end_site ? 1 : 0);
    for (int k = 0; k < 3; ++k) w.f64(j.end_site[k]);
  }
  return std::move(w.bytes);
}

std::string motion_chunk(const LibraryMotion& m) {
  Writer w;
  w.f64(m.fps);
  w.u32(static_cast<std::uint32_t>(m.frame_count()));
  w.u32(static_cast<std::uint32_t>(m.skeleton.size()));
  w.u32(0);  // flags, none in version 1
  w.u32(0);  // reserved (keeps the arrays 8-byte aligned in the chunk)
  w.f32_array(m.rotations.data(), m.rotations.size());
  w.f32_array(m.root_offsets.data(), m.root_offsets.size());
  return std::move(w.bytes);
}

// Version 4: the ground path the sample recipes place, frames x 3 f64.
std::string ground_chunk(const LibraryMotion& m) {
  Writer w;
  w.u32(static_cast<std::uint32_t>(m.frame_count()));
  w.u32(0);  // reserved (keeps the values 8-byte aligned)
  for (double v : m.ground) w.f64(v);
  return std::move(w.bytes);
}

std::string sources_chunk(const LibraryMotion& m) {
  Writer w;
  w.u32(static_cast<std::uint32_t>(m.sources.size()));
  for (const std::string& s : m.sources) w.str(s);
  return std::move(w.bytes);
}

void write_portals(Writer& w, const std::vector<Portal>& portals) {
  w.u32(static_cast<std::uint32_t>(portals.size()));
  w.u32(kPortalSize);
  for (const Portal& p : portals) {
    w.u8(static_cast<std::uint8_t>(p.side));
    w.u8(0);
    w.u8(0);
    w.u8(0);
    w.i32(p.face);
    w.f32(p.x);
    w.f32(p.y);
    w.f32(p.heading);
    w.i32(p.pose_frame);
    w.i32(p.partner);
  }
}

// One solid box: min x, y, z, max x, y, z (the patch fields' solid and each solids record).
void write_solid(Writer& w, const Patch::Solid& b) {
  for (float v : {b.min_x, b.min_y, b.min_z, b.max_x, b.max_y, b.max_z}) w.f32(v);
}

// Version 3: the prop's solids (Patch::solids), the fifth PTCH table.
void write_solids(Writer& w, const std::vector<Patch::Solid>& solids) {
  w.u32(static_cast<std::uint32_t>(solids.size()));
  w.u32(kSolidSize);
  for (const Patch::Solid& b : solids) write_solid(w, b);
}

// Version 4: the sample recipes and their runs, the sixth and seventh PTCH
// tables (both empty when the patch stores its samples).
void write_recipes(Writer& w, const Patch& p, bool as_recipes) {
  w.u32(as_recipes ? static_cast<std::uint32_t>(p.recipes.size()) : 0);
  w.u32(kRecipeSize);
  if (as_recipes) {
    for (const SampleRecipe& r : p.recipes) {
      w.i32(r.first_run);
      w.i32(r.run_count);
      for (double v : {r.length, r.dx, r.dy, r.dyaw}) w.f64(v);
    }
  }
  w.u32(as_recipes ? static_cast<std::uint32_t>(p.recipe_runs.size()) : 0);
  w.u32(kRunSize);
  if (as_recipes) {
    for (const SampleRun& r : p.recipe_runs) {
      w.i32(r.first_frame);
      w.i32(r.frame_count);
      for (double v : {r.theta, r.cos_theta, r.sin_theta, r.tx, r.ty}) w.f64(v);
    }
  }
}

// `as_recipes`: the samples table stays empty, the recipes remake it.
std::string patch_chunk(const Patch& p, bool as_recipes) {
  Writer w;
  w.str(p.name);
  w.str(p.motion_type);
  w.u32(kPatchFieldsSizeV2);
  w.u8(static_cast<std::uint8_t>(p.kind));
  w.u8(p.open_sides);
  w.u16(p.complete_masks);
  w.f32(p.size_x);
  w.f32(p.size_y);
  w.f32(p.size_z);
  write_solid(w, p.solid);
  write_portals(w, p.entries);
  write_portals(w, p.exits);
  w.u32(static_cast<std::uint32_t>(p.connections.size()));
  w.u32(kConnectionSize);
  for (const Connection& c : p.connections) {
    w.i32(c.entry);
    w.i32(c.exit);
    w.i32(c.first_sample);
    w.i32(c.sample_count);
    w.i32(c.jumps);
    w.f32(c.edit_dx);
    w.f32(c.edit_dy);
    w.f32(c.edit_dyaw);
    w.u16(c.valid_masks);
    w.u16(0);
  }
  w.u32(as_recipes ? 0 : static_cast<std::uint32_t>(p.samples.size()));
  w.u32(kSampleSize);
  if (!as_recipes) {
    for (const RootSample& s : p.samples) {
      w.i32(s.frame);
      w.f32(s.x);
      w.f32(s.y);
      w.f32(s.yaw);
    }
  }
  write_solids(w, p.solids);
  write_recipes(w, p, as_recipes);
  return std::move(w.bytes);
}

// ---- reading -------------------------------------------------------------

// A record count, checked against the chunk before anything is allocated:
// each record takes at least `min_bytes`.
std::uint32_t read_count(Reader& r, const char* what, size_t min_bytes) {
  const std::uint32_t n = r.u32(what);
  if (n > r.remaining() / min_bytes) r.fail_here(std::string(what) + " " + std::to_string(n) + " does not fit the chunk");
  return n;
}

Skeleton read_skeleton(Reader r) {
  Skeleton s;
  const std::uint32_t n = read_count(r, "joint count", 30);
  s.joints.resize(n);
  for (Joint& j : s.joints) {
    j.name = r.str("joint name");
    if (!valid_utf8(j.name)) r.fail_here("joint " + std::to_string(&j - s.joints.data()) + ": name is not valid UTF-8");
    j.parent = r.i32("joint parent");
    for (int k = 0; k < 3; ++k) j.offset[k] = r.f64("joint offset");
    const std::uint8_t channels = r.u8("channel count");
    if (channels > 6) r.fail_here("joint " + std::to_string(&j - s.joints.data()) + " has " + std::to_string(channels) + " channels (at most 6)");
    for (int c = 0; c < channels; ++c) {
      const std::uint8_t v = r.u8("channel");
      if (v > static_cast<int>(Channel::Zrotation)) r.fail_here("unknown channel code " + std::to_string(v));
      j.channels.push_back(static_cast<Channel>(v));
    }
    j.has_end_site = r.u8("end site flag") != 0;
    for (int k = 0; k < 3; ++k) j.end_site[k] = r.f64("end site");
  }
  if (!s.joints.empty()) {
    try {
      s.validate();
    } catch (const Error& e) {
      r.fail_here(std::string("bad skeleton: ") + e.what());
    }
  }
  return s;
}

void read_motion(Reader r, LibraryMotion& m) {
  m.fps = r.f64("fps");
  const std::uint32_t frames = r.u32("frame count");
  const std::uint32_t joints = r.u32("joint count");
  r.u32("flags");
  r.u32("reserved");
  if (joints != static_cast<std::uint32_t>(m.skeleton.size()))
    r.fail_here("motion has " + std::to_string(joints) + " joints, the skeleton " + std::to_string(m.skeleton.size()));
  const std::uint64_t rot = static_cast<std::uint64_t>(frames) * joints * 4;
  const std::uint64_t off = static_cast<std::uint64_t>(frames) * 3;
  if ((rot + off) * 4 != r.remaining())
    r.fail_here("motion arrays of " + std::to_string(frames) + " frames x " + std::to_string(joints) +
                " joints need " + std::to_string((rot + off) * 4) + " bytes, the chunk has " +
                std::to_string(r.remaining()));
  r.f32_array(m.rotations, rot, "rotations");
  r.f32_array(m.root_offsets, off, "root offsets");
}

void read_ground(Reader r, LibraryMotion& m) {
  const std::uint32_t frames = r.u32("ground frame count");
  r.u32("reserved");
  if (frames != static_cast<std::uint32_t>(m.frame_count()))
    r.fail_here("ground path of " + std::to_string(frames) + " frames, the motion has " +
                std::to_string(m.frame_count()));
  if (r.remaining() / 24 < frames) r.need(static_cast<size_t>(frames) * 24, "ground path");
  m.ground.resize(static_cast<size_t>(frames) * 3);
  for (double& v : m.ground) {
    v = r.f64("ground path");
    if (!std::isfinite(v)) r.fail_here("ground path value not finite");
  }
}

void read_sources(Reader r, LibraryMotion& m) {
  const std::uint32_t n = read_count(r, "source count", 4);
  m.sources.resize(n);
  for (auto& s : m.sources) s = r.str("source name");
}

// A record table: count, record size (>= the version 1 size), records.
template <typename Fn>
void read_table(Reader& r, std::uint32_t min_record, const char* what, Fn&& read_one) {
  const std::uint32_t count = r.u32(what);
  const std::uint32_t size = r.u32(what);
  if (size < min_record)
    r.fail_here(std::string(what) + " records of " + std::to_string(size) + " bytes (at least " +
                std::to_string(min_record) + ")");
  if (count > r.remaining() / size)
    r.fail_here("truncated: " + std::to_string(count) + " " + what + " of " + std::to_string(size) + " bytes need " +
                std::to_string(static_cast<std::uint64_t>(count) * size) + " bytes, " + std::to_string(r.remaining()) +
                " left");
  // Fields are read in place (the record size is >= the fields read, and
  // count * size fits the chunk); bytes of later fields are skipped.
  for (std::uint32_t i = 0; i < count; ++i) {
    const size_t start = r.position();
    read_one(r);
    r.skip(start + size - r.position(), what);
  }
}

std::vector<Portal> read_portals(Reader& r, const char* what) {
  std::vector<Portal> out;
  read_table(r, kPortalSize, what, [&](Reader& rec) {
    Portal p;
    const std::uint8_t side = rec.u8("side");
    if (side > static_cast<int>(Side::Face)) rec.fail_here(std::string(what) + ": unknown side " + std::to_string(side));
    p.side = static_cast<Side>(side);
    rec.skip(3, "padding");
    p.face = rec.i32("face");
    p.x = rec.f32("x");
    p.y = rec.f32("y");
    p.heading = rec.f32("heading");
    p.pose_frame = rec.i32("pose frame");
    p.partner = rec.i32("partner");
    out.push_back(p);
  });
  return out;
}

// Version 1 stored no solid. Tiles have none; a prop takes the solid its
// builder recorded in build_info; otherwise (row parts, hand-made patches)
// the builders' rule is used: the prop is centred in its patch box, which is
// the prop grown by the default margin (0.4 m, at most a quarter of the side)
// on every side face, and fills the patch's height. (A rebuilt library
// stores the exact solid.)
// The prop builder's build_info records the solid as "prop_in_patch":
// [min x, min y, 0, max x, max y, height] next to "patch": NAME (merged
// libraries nest earlier build_info as escaped JSON strings, so the
// backslashes are dropped before searching).
bool solid_from_build_info(const std::string& info, const std::string& name, Patch::Solid& out) {
  std::string flat;
  flat.reserve(info.size());
  for (char c : info)
    if (c != '\\') flat += c;
  const std::string key = "\"patch\": \"" + name + "\"";
  for (size_t at = flat.find(key); at != std::string::npos; at = flat.find(key, at + 1)) {
    // The record ends where the next builder's record starts.
    const size_t end = flat.find("\"builder\"", at);
    const size_t v = flat.find("\"prop_in_patch\": [", at);
    if (v == std::string::npos || (end != std::string::npos && v > end)) continue;
    float f[6];
    const char* c = flat.c_str() + v + 18;
    int n = 0;
    for (; n < 6; ++n) {
      char* stop = nullptr;
      f[n] = std::strtof(c, &stop);
      if (stop == c || !std::isfinite(f[n])) break;
      c = stop;
      while (*c == ',' || *c == ' ') ++c;
    }
    if (n < 6 || !(f[0] <= f[3] && f[1] <= f[4] && f[2] <= f[5])) continue;
    out = {f[0], f[1], f[2], f[3], f[4], f[5]};
    return true;
  }
  return false;
}

Patch::Solid version1_solid(const Patch& p, const std::string& build_info) {
  Patch::Solid s;
  if (p.kind == PatchKind::Tile || p.kind == PatchKind::Transition) return s;
  if (p.kind == PatchKind::Prop && solid_from_build_info(build_info, p.name, s)) return s;
  const float margin = 0.4f;
  const float mx = std::min(margin, 0.25f * p.size_x), my = std::min(margin, 0.25f * p.size_y);
  s.min_x = mx;
  s.min_y = my;
  s.max_x = p.size_x - mx;
  s.max_y = p.size_y - my;
  s.max_z = p.size_z;
  return s;
}

// The reverse of write_solid.
Patch::Solid read_solid(Reader& r) {
  Patch::Solid b;
  b.min_x = r.f32("solid min x");
  b.min_y = r.f32("solid min y");
  b.min_z = r.f32("solid min z");
  b.max_x = r.f32("solid max x");
  b.max_y = r.f32("solid max y");
  b.max_z = r.f32("solid max z");
  return b;
}

std::vector<Patch::Solid> read_solids(Reader& r) {
  std::vector<Patch::Solid> out;
  read_table(r, kSolidSize, "solids", [&](Reader& rec) { out.push_back(read_solid(rec)); });
  return out;
}

void read_recipes(Reader& r, Patch& p) {
  read_table(r, kRecipeSize, "sample recipes", [&](Reader& rec) {
    SampleRecipe c;
    c.first_run = rec.i32("first run");
    c.run_count = rec.i32("run count");
    for (double* v : {&c.length, &c.dx, &c.dy, &c.dyaw}) *v = rec.f64("recipe edit");
    p.recipes.push_back(c);
  });
  read_table(r, kRunSize, "recipe runs", [&](Reader& rec) {
    SampleRun run;
    run.first_frame = rec.i32("run first frame");
    run.frame_count = rec.i32("run frame count");
    for (double* v : {&run.theta, &run.cos_theta, &run.sin_theta, &run.tx, &run.ty}) *v = rec.f64("run placement");
    p.recipe_runs.push_back(run);
  });
}

Patch read_patch(Reader r, bool& needs_solid) {
  Patch p;
  p.name = r.str("patch name");
  p.motion_type = r.str("motion type");
  const std::uint32_t fields = r.u32("patch field size");
  if (fields < kPatchFieldsSize) r.fail_here("patch fields of " + std::to_string(fields) + " bytes");
  Reader f = r.sub(fields, r.where());
  const std::uint8_t kind = f.u8("kind");
  if (kind > kMaxPatchKind) f.fail_here("unknown patch kind " + std::to_string(kind));
  p.kind = static_cast<PatchKind>(kind);
  p.open_sides = f.u8("open sides");
  p.complete_masks = f.u16("complete masks");
  p.size_x = f.f32("size x");
  p.size_y = f.f32("size y");
  p.size_z = f.f32("size z");
  if (fields >= kPatchFieldsSizeV2) {
    p.solid = read_solid(f);
  } else {
    needs_solid = true;  // derived once build_info is known (library_from_bytes)
  }
  p.entries = read_portals(r, "entries");
  p.exits = read_portals(r, "exits");
  read_table(r, kConnectionSize, "connections", [&](Reader& rec) {
    Connection c;
    c.entry = rec.i32("entry");
    c.exit = rec.i32("exit");
    c.first_sample = rec.i32("first sample");
    c.sample_count = rec.i32("sample count");
    c.jumps = rec.i32("jumps");
    c.edit_dx = rec.f32("edit dx");
    c.edit_dy = rec.f32("edit dy");
    c.edit_dyaw = rec.f32("edit dyaw");
    c.valid_masks = rec.u16("valid masks");
    p.connections.push_back(c);
  });
  read_table(r, kSampleSize, "samples", [&](Reader& rec) {
    RootSample s;
    s.frame = rec.i32("frame");
    s.x = rec.f32("x");
    s.y = rec.f32("y");
    s.yaw = rec.f32("yaw");
    p.samples.push_back(s);
  });
  if (r.remaining() > 0) p.solids = read_solids(r);  // version 3; older patches end here
  if (r.remaining() > 0) read_recipes(r, p);           // version 4
  // Bytes after the known tables belong to later format additions.
  return p;
}

bool finite(float v) { return std::isfinite(v); }

bool valid_solid(const Patch::Solid& b) {
  return finite(b.min_x) && finite(b.min_y) && finite(b.min_z) && finite(b.max_x) && finite(b.max_y) &&
         finite(b.max_z) && b.min_x <= b.max_x && b.min_y <= b.max_y && b.min_z <= b.max_z;
}

// Offsets and End Sites must be finite: a NaN here reaches every pose.
template <class Bad> void check_finite_skeleton(const Skeleton& s, Bad&& bad) {
  for (int j = 0; j < s.size(); ++j) {
    const Joint& joint = s.joints[static_cast<size_t>(j)];
    if (!joint.offset.allFinite() || !joint.end_site.allFinite())
      bad("joint " + std::to_string(j) + " '" + joint.name + "': offset or End Site is not finite");
  }
}

// Every stored rotation is a unit quaternion (w, x, y, z). Stored as float,
// a normalised quaternion has |q|^2 within ~1e-6 of 1; 1e-3 leaves room for
// any writer's rounding and still refuses zeros and unnormalised data.
constexpr double kUnitTolerance = 1e-3;

template <class Bad> void check_unit_rotations(const LibraryMotion& m, Bad&& bad) {
  const std::vector<float>& r = m.rotations;
  for (size_t q = 0; q + 3 < r.size(); q += 4) {
    const double w = r[q], x = r[q + 1], y = r[q + 2], z = r[q + 3];
    const double n2 = w * w + x * x + y * y + z * z;
    if (!(std::abs(n2 - 1.0) <= kUnitTolerance)) {  // (NaN fails too)
      const size_t J = std::max<size_t>(1, static_cast<size_t>(m.skeleton.size()));
      bad("motion rotation of frame " + std::to_string(q / 4 / J) + ", joint " + std::to_string(q / 4 % J) +
          " is not a unit quaternion (|q|^2 = " + std::to_string(n2) + ")");
    }
  }
}

// ---- header seal and chunk layout (format version 3) ------------------------

// Version 3 covers the header itself: its last u32 (reserved, 0, before) is
// the CRC-32 of header bytes 0..27, so a flipped chunk count, payload size or
// payload CRC is caught. Version 1 and 2 files keep 0 there.
std::uint32_t header_crc(const std::string& bytes) { return libfile::crc32(bytes.data(), kHeaderSize - 4); }

void seal_header(std::string& bytes) {
  const std::uint32_t crc = header_crc(bytes);
  for (int i = 0; i < 4; ++i) bytes[28 + i] = static_cast<char>((crc >> (8 * i)) & 0xFF);
}

void check_header_seal(const std::string& bytes, std::uint32_t version, const std::string& source) {
  std::uint32_t stored = 0;
  for (int i = 0; i < 4; ++i) stored |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[28 + i])) << (8 * i);
  if (version >= 3 && stored != header_crc(bytes))
    fail(source + ": header checksum mismatch: the file's header is corrupt");
  // (A v3 file whose version bits flipped to 1 or 2 still has its seal here.)
  if (version < 3 && stored != 0)
    fail(source + ": corrupt header: format version " + std::to_string(version) +
         " keeps bytes 28..31 zero (a damaged version 3 file?)");
}

struct ChunkEntry {
  Tag tag;
  std::uint32_t flags = 0;
  std::uint64_t offset = 0, size = 0;
};

// The chunk table, bounded by the file before anything is allocated, and
// its layout as the writer makes it: chunks in table order, each at the
// first 8-byte aligned offset after the previous one (the first after the
// table), the last ending at the end of the file. So no chunk overlaps or
// repeats another, no bytes hide between chunks, and a table that lost an
// entry does not load as a library without it.
std::vector<ChunkEntry> read_chunk_table(const std::string& bytes, std::uint32_t count, const std::string& source) {
  if (count > (bytes.size() - kHeaderSize) / kChunkEntrySize || count > limits::kMaxLibraryChunks)
    fail(source + ": chunk count " + std::to_string(count) + " does not fit the file's " + std::to_string(bytes.size()) +
         " bytes");
  Reader table(bytes.data(), bytes.size(), source + ": chunk table");
  table.skip(kHeaderSize, "header");
  std::vector<ChunkEntry> entries(count);
  std::uint64_t expected = kHeaderSize + kChunkEntrySize * static_cast<std::uint64_t>(count);
  for (std::uint32_t i = 0; i < count; ++i) {
    ChunkEntry& e = entries[i];
    for (char& c : e.tag) c = static_cast<char>(table.u8("chunk tag"));
    e.flags = table.u32("chunk flags");
    e.offset = table.u64("chunk offset");
    e.size = table.u64("chunk size");
    expected = (expected + 7) / 8 * 8;
    const std::string where = source + ": chunk " + std::to_string(i) + " '" + tag_name(e.tag) + "'";
    if (e.offset != expected)
      fail(where + ": starts at byte " + std::to_string(e.offset) + ", expected " + std::to_string(expected) +
           " (chunks follow each other in table order; the table is corrupt)");
    if (e.size > bytes.size() - e.offset)
      fail(where + ": bytes " + std::to_string(e.offset) + "+" + std::to_string(e.size) + " outside the file's " +
           std::to_string(bytes.size()) + " bytes");
    expected = e.offset + e.size;
  }
  if (expected != bytes.size())
    fail(source + ": the chunks end at byte " + std::to_string(expected) + " but the file has " +
         std::to_string(bytes.size()) + " bytes (a chunk is missing from the table; the table is corrupt)");
  return entries;
}


// The library's text, skeleton and motion arrays.
void validate_motion(const Library& lib, const std::string& source) {
  auto bad = [&](const std::string& what) { fail(source + ": " + what); };
  const LibraryMotion& m = lib.motion;
  const int J = m.skeleton.size();
  if (!valid_utf8(lib.build_info)) bad("build info is not valid UTF-8 text");
  for (int j = 0; j < J; ++j)
    if (!valid_utf8(m.skeleton.joints[j].name)) bad("joint " + std::to_string(j) + ": name is not valid UTF-8");
  if (J > 0) {
    try {
      m.skeleton.validate();
    } catch (const Error& e) {
      bad(std::string("bad skeleton: ") + e.what());
    }
  }
  check_finite_skeleton(m.skeleton, bad);
  for (size_t i = 0; i < m.sources.size(); ++i)
    if (!valid_utf8(m.sources[i])) bad("source " + std::to_string(i) + ": name is not valid UTF-8");
  if (!(std::isfinite(m.fps) && m.fps > 0)) bad("motion fps " + std::to_string(m.fps) + " must be > 0");
  if (J == 0 && !m.rotations.empty()) bad("motion has rotations but no skeleton");
  if (J > 0 && m.rotations.size() % (4 * static_cast<size_t>(J)) != 0)
    bad("motion rotations (" + std::to_string(m.rotations.size()) + " values) are not frames x " + std::to_string(J) +
        " joints x 4");
  const int F = m.frame_count();
  if (m.root_offsets.size() != 3 * static_cast<size_t>(F))
    bad("motion has " + std::to_string(F) + " frames but " + std::to_string(m.root_offsets.size()) +
        " root offset values (want frames x 3)");
  check_unit_rotations(m, bad);
  for (size_t i = 0; i < m.root_offsets.size(); ++i)
    if (!finite(m.root_offsets[i])) bad("motion root offset value " + std::to_string(i) + " is not finite");
}

// One patch against the motion's F frames.
void validate_patch(const Patch& p, size_t pi, int F, const std::string& source) {
  auto bad = [&](const std::string& what) { fail(source + ": " + what); };
  if (!valid_utf8(p.name) || !valid_utf8(p.motion_type))
    bad("patch " + std::to_string(pi) + ": name or motion type is not valid UTF-8");
  const std::string where = "patch " + std::to_string(pi) + " '" + p.name + "'";
  if (static_cast<int>(p.kind) > kMaxPatchKind) bad(where + ": unknown kind " + std::to_string(static_cast<int>(p.kind)));
  if (!(finite(p.size_x) && finite(p.size_y) && finite(p.size_z) && p.size_x >= 0 && p.size_y >= 0 && p.size_z >= 0))
    bad(where + ": size must be finite and >= 0");
  if (!valid_solid(p.solid)) bad(where + ": solid must be finite with min <= max on every axis");
  for (size_t i = 0; i < p.solids.size(); ++i)
    if (!valid_solid(p.solids[i]) || p.solids[i].empty())
      bad(where + ": solids " + std::to_string(i) + " must be finite with min < max in x and y, min <= max in z");
  const int E = static_cast<int>(p.entries.size()), X = static_cast<int>(p.exits.size());
  const int S = static_cast<int>(p.samples.size());
  auto check_portals = [&](const std::vector<Portal>& list, const char* what, int partners) {
    for (size_t i = 0; i < list.size(); ++i) {
      const Portal& q = list[i];
      const std::string at = where + ": " + what + " " + std::to_string(i);
      if (static_cast<int>(q.side) > static_cast<int>(Side::Face)) bad(at + ": unknown side");
      if (!(finite(q.x) && finite(q.y) && finite(q.heading))) bad(at + ": position/heading not finite");
      if (q.pose_frame < 0 || q.pose_frame >= F)
        bad(at + ": pose frame " + std::to_string(q.pose_frame) + " outside the motion's " + std::to_string(F) +
            " frames");
      if (q.partner < -1 || q.partner >= partners)
        bad(at + ": partner " + std::to_string(q.partner) + " outside -1.." + std::to_string(partners - 1));
      if (q.side == Side::Face && q.face < 0) bad(at + ": face side needs a face index >= 0");
    }
  };
  // Entries have no partner in version 1 (-1) but the range check is harmless.
  check_portals(p.entries, "entry", X);
  check_portals(p.exits, "exit", E);
  for (size_t i = 0; i < p.connections.size(); ++i) {
    const Connection& c = p.connections[i];
    const std::string at = where + ": connection " + std::to_string(i);
    if (c.entry < 0 || c.entry >= E) bad(at + ": entry " + std::to_string(c.entry) + " outside 0.." + std::to_string(E - 1));
    if (c.exit < 0 || c.exit >= X) bad(at + ": exit " + std::to_string(c.exit) + " outside 0.." + std::to_string(X - 1));
    if (c.first_sample < 0 || c.sample_count < 0 || c.first_sample > S - c.sample_count)
      bad(at + ": samples " + std::to_string(c.first_sample) + "+" + std::to_string(c.sample_count) + " outside the " +
          std::to_string(S) + " samples");
    if (c.jumps < 0) bad(at + ": negative jump count");
    if (!(finite(c.edit_dx) && finite(c.edit_dy) && finite(c.edit_dyaw))) bad(at + ": edit not finite");
  }
  for (size_t i = 0; i < p.samples.size(); ++i) {
    const RootSample& s = p.samples[i];
    if (s.frame < 0 || s.frame >= F)
      bad(where + ": sample " + std::to_string(i) + ": frame " + std::to_string(s.frame) + " outside the motion's " +
          std::to_string(F) + " frames");
    if (!(finite(s.x) && finite(s.y) && finite(s.yaw))) bad(where + ": sample " + std::to_string(i) + " not finite");
  }
}

// Version 4: the samples of the patches that store recipes, remade (every
// recipe checked, and the total bounded, before anything is allocated).
void remake_recipe_samples(Library& lib, std::uint32_t version, const std::string& source) {
  std::int64_t total = 0;
  for (size_t i = 0; i < lib.patches.size(); ++i) {
    const Patch& p = lib.patches[i];
    if (p.recipes.empty() && p.recipe_runs.empty()) continue;
    const std::string where = source + ": patch " + std::to_string(i) + " '" + p.name + "': ";
    if (version < 4) fail(where + "sample recipes in a format version " + std::to_string(version) + " file");
    if (!p.samples.empty()) fail(where + "stores both samples and sample recipes");
    const std::string problem = recipe_problem(p, lib.motion);
    if (!problem.empty()) fail(where + problem);
    for (const SampleRun& run : p.recipe_runs) total += run.frame_count;
    if (total > limits::kMaxLibrarySamples)
      fail(where + "the recipes play more than " + std::to_string(limits::kMaxLibrarySamples) +
           " samples (docs/limits.md)");
  }
  for (Patch& p : lib.patches)
    if (!p.recipes.empty()) p.samples = remake_samples(p, lib.motion);
}

}  // namespace

void validate_library(const Library& lib, const std::string& source) {
  validate_motion(lib, source);
  const int F = lib.motion.frame_count();
  for (size_t pi = 0; pi < lib.patches.size(); ++pi) validate_patch(lib.patches[pi], pi, F, source);
}

std::string library_to_bytes(const Library& lib) {
  validate_library(lib, "save_library");
  // A patch stores its recipes instead of its samples only when they remake
  // the samples bit for bit (else, e.g. after an edit, the samples).
  std::vector<char> as_recipes;
  for (const Patch& p : lib.patches) as_recipes.push_back(recipes_remake_samples(p, lib.motion));
  const bool any_recipes = std::find(as_recipes.begin(), as_recipes.end(), 1) != as_recipes.end();
  std::vector<Chunk> chunks;
  chunks.push_back({kInfo, 0, lib.build_info});
  chunks.push_back({kSkeleton, kChunkRequired, skeleton_chunk(lib.motion.skeleton)});
  chunks.push_back({kMotion, kChunkRequired, motion_chunk(lib.motion)});
  if (any_recipes) chunks.push_back({kGround, kChunkRequired, ground_chunk(lib.motion)});
  chunks.push_back({kSources, 0, sources_chunk(lib.motion)});
  for (size_t i = 0; i < lib.patches.size(); ++i)
    chunks.push_back({kPatch, 0, patch_chunk(lib.patches[i], as_recipes[i] != 0)});

  Writer w;
  w.bytes.append(kMagic, 8);
  w.u32(kLibraryFormatVersion);
  w.u32(static_cast<std::uint32_t>(chunks.size()));
  w.u64(0);  // payload size, below
  w.u32(0);  // crc, below
  w.u32(0);
  size_t offset = kHeaderSize + kChunkEntrySize * chunks.size();
  for (const Chunk& c : chunks) {
    offset = (offset + 7) / 8 * 8;
    w.bytes.append(c.tag.data(), 4);
    w.u32(c.flags);
    w.u64(offset);
    w.u64(c.bytes.size());
    offset += c.bytes.size();
  }
  for (const Chunk& c : chunks) {
    w.pad_to(8);
    w.bytes += c.bytes;
  }
  std::string out = std::move(w.bytes);
  const std::uint64_t payload = out.size() - kHeaderSize;
  for (int i = 0; i < 8; ++i) out[16 + i] = static_cast<char>((payload >> (8 * i)) & 0xFF);
  const std::uint32_t crc = libfile::crc32(out.data() + kHeaderSize, payload);
  for (int i = 0; i < 4; ++i) out[24 + i] = static_cast<char>((crc >> (8 * i)) & 0xFF);
  seal_header(out);
  return out;
}

void save_library(const Library& lib, const std::string& path) {
  write_file_atomically(path, library_to_bytes(lib));
}

Library library_from_bytes(const std::string& bytes, const std::string& source) {
  Reader head(bytes.data(), bytes.size(), source);
  if (bytes.size() < kHeaderSize)
    fail(source + ": not a patch library: " + std::to_string(bytes.size()) + " bytes, shorter than the " +
         std::to_string(kHeaderSize) + "-byte header (truncated?)");
  if (std::memcmp(bytes.data(), kMagic, 8) != 0) fail(source + ": not a patch library (wrong magic number)");
  head.skip(8, "magic");
  const std::uint32_t version = head.u32("version");
  if (version > kLibraryFormatVersion)
    fail(source + ": patch library format version " + std::to_string(version) +
         " is newer than this MotionPatch reads (up to version " + std::to_string(kLibraryFormatVersion) +
         "); update MotionPatch or rebuild the library");
  if (version == 0) fail(source + ": bad patch library format version 0");
  const std::uint32_t chunk_count = head.u32("chunk count");
  const std::uint64_t payload = head.u64("payload size");
  const std::uint32_t crc = head.u32("checksum");
  if (payload != bytes.size() - kHeaderSize) {
    if (payload > bytes.size() - kHeaderSize)
      fail(source + ": truncated: the header announces " + std::to_string(payload + kHeaderSize) + " bytes, the file has " +
           std::to_string(bytes.size()));
    fail(source + ": " + std::to_string(bytes.size() - kHeaderSize - payload) +
         " unexpected bytes after the end announced in the header");
  }
  if (libfile::crc32(bytes.data() + kHeaderSize, payload) != crc)
    fail(source + ": checksum mismatch: the file is corrupt");
  check_header_seal(bytes, version, source);
  const std::vector<ChunkEntry> entries = read_chunk_table(bytes, chunk_count, source);
  Library lib;
  bool have_skeleton = false, have_motion = false;
  std::vector<size_t> without_solid;  // version-1 patch records
  for (size_t i = 0; i < entries.size(); ++i) {
    const Tag& tag = entries[i].tag;
    const std::uint32_t flags = entries[i].flags;
    const std::uint64_t offset = entries[i].offset;
    const std::uint64_t size = entries[i].size;
    const std::string where = source + ": chunk " + std::to_string(i) + " '" + tag_name(tag) + "'";
    Reader r(bytes.data() + offset, size, where);
    if (tag == kInfo) {
      lib.build_info.assign(bytes.data() + offset, size);
    } else if (tag == kSkeleton) {
      if (have_skeleton) fail(where + ": a second skeleton chunk");
      lib.motion.skeleton = read_skeleton(r);
      have_skeleton = true;
    } else if (tag == kMotion) {
      if (!have_skeleton) fail(where + ": motion chunk before the skeleton chunk");
      if (have_motion) fail(where + ": a second motion chunk");
      read_motion(r, lib.motion);
      have_motion = true;
    } else if (tag == kGround) {
      if (!have_motion || !lib.motion.ground.empty()) fail(where + ": a ground path chunk not right after one motion chunk");
      read_ground(r, lib.motion);
    } else if (tag == kSources) {
      read_sources(r, lib.motion);
    } else if (tag == kPatch) {
      bool needs_solid = false;
      lib.patches.push_back(read_patch(r, needs_solid));
      if (needs_solid) without_solid.push_back(lib.patches.size() - 1);
    } else if (flags & kChunkRequired) {
      fail(where + ": required chunk unknown to this MotionPatch (written by a newer version?)");
    }  // else: an optional chunk from a later version, skipped
  }
  if (!have_skeleton || !have_motion) fail(source + ": the library has no " + std::string(have_skeleton ? "motion" : "skeleton") + " chunk");
  for (size_t i : without_solid) lib.patches[i].solid = version1_solid(lib.patches[i], lib.build_info);
  remake_recipe_samples(lib, version, source);
  validate_library(lib, source);
  return lib;
}

Library load_library(const std::string& path) { return library_from_bytes(read_file(path), path); }

}  // namespace mp
