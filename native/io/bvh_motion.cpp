// Frame lines of the MOTION section: counted, then parsed, in line-aligned
// chunks on threads of their own (io/bvh_motion.h). Numbers come from the
// decimal parser of io/decimal.h (bit-identical to std::from_chars);
// rotations come from motion/euler_quat.h (all half-angle sines and cosines
// of a frame in one vectorised loop).
#include "io/bvh_motion.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "common/error.h"
#include "common/parallel.h"
#include "common/text.h"
#include "io/decimal.h"
#include "motion/euler_quat.h"

namespace mp::bvh_motion {
namespace {

// Chunks per reading thread: small enough pieces that the thread done first
// takes over the rest (a chunk is then at most ~1/16 of a thread's share).
constexpr std::size_t kChunksPerThread = 16;

// fn(part) for part in [0, parts), one thread per part; the exception of
// the lowest part that threw is rethrown.
template <class Fn>
void run_parts(int parts, Fn&& fn) {
  parallel_tasks(parts, parts, [&](int part, int) { fn(part); });
}

// fn(item) for item in [0, items) on `workers` threads (0: one per item),
// each taking the next item when done with one, so both cores stay busy to
// the end whatever the chunks' densities or the threads' start times.
template <class Fn>
void run_items(int workers, std::size_t items, Fn&& fn) {
  const std::size_t asked = workers > 0 ? static_cast<std::size_t>(workers) : items;
  const int threads = static_cast<int>(std::max<std::size_t>(std::min({asked, items, std::size_t{kMaxThreads}}), 1));
  parallel_tasks(threads, static_cast<int>(items), [&](int item, int) { fn(static_cast<std::size_t>(item)); });
}

// The end of the line starting at p: its '\n', or `end`.
const char* line_end(const char* p, const char* end) {
  const char* nl = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
  return nl ? nl : end;
}

bool blank(const char* p, const char* le) {
  while (p < le && is_space(*p)) ++p;
  return p == le;
}

// Counts the chunk's newlines and frame (non-blank) lines.
void count_lines(Chunk& c) {
  for (const char* p = c.begin; p < c.end;) {
    const char* le = line_end(p, c.end);
    if (!blank(p, le)) ++c.frame_lines;
    if (le == c.end) break;
    ++c.newlines;
    p = le + 1;
  }
}

// The line number of the chunk's `nth` frame line (0-based; it exists).
long line_of_frame_line(const Chunk& c, std::int64_t nth) {
  long line = c.first_line;
  for (const char* p = c.begin; p < c.end; ++line) {
    const char* le = line_end(p, c.end);
    if (!blank(p, le) && nth-- == 0) return line;
    if (le == c.end) break;
    p = le + 1;
  }
  return line;  // (not reached: count_lines counted the line)
}

// [begin, end) cut into `parts` pieces at the line starts after equal steps.
std::vector<Chunk> split_lines(const char* begin, const char* end, int parts) {
  std::vector<Chunk> chunks(static_cast<std::size_t>(parts));
  const std::size_t bytes = static_cast<std::size_t>(end - begin);
  const char* at = begin;
  for (int i = 0; i < parts; ++i) {
    chunks[i].begin = at;
    if (i + 1 < parts) {
      const char* target = std::max(at, begin + bytes / static_cast<std::size_t>(parts) * static_cast<std::size_t>(i + 1));
      const char* le = line_end(target, end);
      at = le == end ? end : le + 1;
    } else {
      at = end;
    }
    chunks[i].end = at;
  }
  return chunks;
}

// What to do with each value of a frame line, precomputed from the
// channels. A value v is stored as v * multiplier + addend, one formula for
// every slot (no branch on the channel kind or the position rule): the
// addend -0.0 is the exact identity, x + -0.0 being x bit for bit (also for
// x = -0.0, which + 0.0 would turn into +0.0), so the results are those of
// v * scale, OFFSET + v * scale and v * degrees-to-radians.
struct FramePlan {
  struct Slot {
    std::int32_t target;  // index into the frame's translations (position) or angles (rotation)
    bool position;
    double multiplier;    // scale (position) or degrees to radians (rotation)
    double addend;        // OFFSET of a position under the Add rule, else -0.0 (x + -0.0 is x, bit for bit)
  };
  std::vector<Slot> slots;
  std::vector<double> rest_translations;  // joints x 3: OFFSETs
  std::vector<int> rotated;               // joints with rotation channels
  std::vector<int> unrotated;             // joints without (identity)
  std::vector<int> rot_axes;              // joints x 3 axis indices, file order
  std::vector<int> rot_count;             // joints
};

FramePlan make_plan(const Skeleton& skel, const std::vector<ChannelSlot>& slots, const BvhOptions& opt) {
  FramePlan plan;
  const int n = skel.size();
  plan.rest_translations.resize(static_cast<size_t>(n) * 3);
  plan.rot_axes.assign(static_cast<size_t>(n) * 3, 0);
  plan.rot_count.assign(n, 0);
  for (int j = 0; j < n; ++j) {
    store_vec3(skel.joints[j].offset, &plan.rest_translations[static_cast<size_t>(j) * 3]);
    plan.rot_count[j] = skel.joints[j].rotation_order(&plan.rot_axes[static_cast<size_t>(j) * 3]);
    (plan.rot_count[j] > 0 ? plan.rotated : plan.unrotated).push_back(j);
  }
  std::vector<int> seen(n, 0);
  for (const ChannelSlot& s : slots) {
    FramePlan::Slot slot;
    slot.position = is_position(s.channel);
    if (slot.position) {
      const int a = channel_axis(s.channel);
      slot.target = s.joint * 3 + a;
      slot.multiplier = opt.scale;
      slot.addend = opt.position_mode == PositionMode::Add ? skel.joints[s.joint].offset[a] : -0.0;
    } else {
      slot.target = s.joint * 3 + seen[s.joint]++;
      slot.multiplier = M_PI / 180.0;
      slot.addend = -0.0;
    }
    plan.slots.push_back(slot);
  }
  return plan;
}

// The values of the frame line at p, stored by the plan: positions into
// `trans` (already the rest translations), rotations into `angles`
// (radians). Returns an empty string or the error; on success p is at the
// line's '\n' (or text_end). kNewlineEnd: text_end[-1] is '\n', so every
// scan of the line stops at a byte before text_end and none needs to
// compare with it (io/decimal.h).
template <bool kNewlineEnd>
std::string scan_frame_line(const char*& p, const char* text_end, int f, long line, const Skeleton& skel,
                            const FramePlan& plan, const std::string& source, double* trans, double* angles) {
  const size_t expected = plan.slots.size();
  double* const outputs[2] = {angles, trans};
  size_t k = 0;
  for (;;) {
    while ((kNewlineEnd || p < text_end) && is_space(*p)) ++p;
    if ((!kNewlineEnd && p >= text_end) || *p == '\n') break;
    const char* token = p;
    double v;
    if (!scan_decimal<kNewlineEnd>(p, text_end, v)) {
      return located(source, line,
                     "frame " + std::to_string(f) + ": expected a finite number, found '" +
                         printable(std::string_view(token, static_cast<size_t>(p - token))) + "'");
    }
    if (k < expected) {
      const FramePlan::Slot& slot = plan.slots[k];
      const double t = v * slot.multiplier + slot.addend;
      if (!std::isfinite(t)) {  // (only a scaled position can overflow)
        return located(source, line, "frame " + std::to_string(f) + ": position of joint '" +
                                         skel.joints[slot.target / 3].name + "' overflows");
      }
      outputs[slot.position][slot.target] = t;
    }
    ++k;
  }
  if (k != expected) {
    return located(source, line,
                   "frame " + std::to_string(f) + ": expected " + std::to_string(expected) +
                       " values (one per channel), found " + std::to_string(k));
  }
  return {};
}

// The frame's rotations from its angles: identity for joints without
// rotation channels, else R(axis0, a0) R(axis1, a1) R(axis2, a2) in file
// order (motion/euler_quat.h). `sin`, `cos`: scratch of the angles' size.
void store_rotations(const FramePlan& plan, const std::vector<double>& angles, std::vector<double>& sines,
                     std::vector<double>& cosines, double* rot) {
  for (int j : plan.unrotated) {
    rot[4 * j] = 1.0;
    rot[4 * j + 1] = rot[4 * j + 2] = rot[4 * j + 3] = 0.0;
  }
  half_angle_sin_cos(angles.data(), static_cast<std::int64_t>(angles.size()), sines.data(), cosines.data());
  for (int j : plan.rotated) {
    const std::size_t at = 3 * static_cast<std::size_t>(j);
    euler_quat(&plan.rot_axes[at], &sines[at], &cosines[at], plan.rot_count[j], rot + 4 * j);
  }
}

// Parses the chunk's frame lines in order; returns "" or the first error.
std::string parse_chunk(const Chunk& c, const FramePlan& plan, const std::string& source, Database& db) {
  const Skeleton& skel = db.skeleton;
  std::vector<double> angles(static_cast<size_t>(skel.size()) * 3, 0.0), sines(angles.size()), cosines(angles.size());
  int f = static_cast<int>(c.first_frame);
  long line = c.first_line;
  const bool newline_end = c.end > c.begin && c.end[-1] == '\n';  // (every chunk but perhaps the last)
  for (const char* p = c.begin; p < c.end; ++line) {
    while (p < c.end && is_space(*p)) ++p;
    if (p < c.end && *p != '\n') {  // a frame line (locate_frame_lines counted it)
      double* trans = db.translation(f, 0);
      std::copy(plan.rest_translations.begin(), plan.rest_translations.end(), trans);
      std::string error = newline_end ? scan_frame_line<true>(p, c.end, f, line, skel, plan, source, trans, angles.data())
                                      : scan_frame_line<false>(p, c.end, f, line, skel, plan, source, trans, angles.data());
      if (!error.empty()) return error;
      store_rotations(plan, angles, sines, cosines, db.rotation(f, 0));
      ++f;
    }
    if (p >= c.end) break;
    ++p;  // past the '\n'
  }
  return {};
}

}  // namespace

int motion_threads(const BvhOptions& opt, std::size_t bytes) {
  const int asked = thread_count(opt.threads);
  const std::size_t by_size = bytes / static_cast<std::size_t>(std::max<std::int64_t>(opt.min_chunk_bytes, 1)) + 1;
  return static_cast<int>(
      std::min({static_cast<std::size_t>(std::max(asked, 1)), by_size, static_cast<std::size_t>(kMaxThreads)}));
}

int motion_chunks(int threads, const BvhOptions& opt, std::size_t bytes) {
  if (threads < 2) return 1;
  const std::size_t by_size = bytes / static_cast<std::size_t>(std::max<std::int64_t>(opt.min_chunk_bytes, 1)) + 1;
  return static_cast<int>(std::min(static_cast<std::size_t>(threads) * kChunksPerThread, by_size));
}

std::vector<Chunk> locate_frame_lines(const char* begin, const char* end, long first_line, int frames, int parts,
                                      const std::string& source, int threads) {
  std::vector<Chunk> chunks = split_lines(begin, end, parts);
  run_items(threads, chunks.size(), [&](std::size_t i) { count_lines(chunks[i]); });
  std::int64_t frame = 0;
  long line = first_line;
  for (Chunk& c : chunks) {
    c.first_line = line;
    c.first_frame = frame;
    if (frame + c.frame_lines > frames) {  // the first line past the header's count, as read in order
      fail_at(source, line_of_frame_line(c, frames - frame),
              "'Frames: " + std::to_string(frames) + "' but more motion data follows");
    }
    frame += c.frame_lines;
    line += static_cast<long>(c.newlines);
  }
  if (frame != frames) {
    fail_at(source, line, "truncated MOTION section: 'Frames: " + std::to_string(frames) + "' but only " +
                              std::to_string(frame) + " frame lines found");
  }
  return chunks;
}

void allocate_frames(Database& db, int frames, int threads) {
  if (threads < 2) {
    db.resize_frames(frames);
    return;
  }
  const std::size_t joint_frames = static_cast<std::size_t>(frames) * static_cast<std::size_t>(db.joint_count());
  run_parts(2, [&](int part) {
    if (part == 0)
      db.rotations.resize(joint_frames * 4);
    else
      db.translations.resize(joint_frames * 3);
  });
}

void parse_frame_lines(const std::vector<Chunk>& chunks, const std::vector<ChannelSlot>& slots, const BvhOptions& opt,
                       const std::string& source, Database& db, int threads) {
  const FramePlan plan = make_plan(db.skeleton, slots, opt);
  std::vector<std::string> errors(chunks.size());
  run_items(threads, chunks.size(), [&](std::size_t i) { errors[i] = parse_chunk(chunks[i], plan, source, db); });
  for (const std::string& e : errors) {
    if (!e.empty()) fail(e);  // chunks are in file order: the first error is the earliest line
  }
}

}  // namespace mp::bvh_motion
