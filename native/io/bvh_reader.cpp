// Strict, fast BVH reader. The HIERARCHY and the motion header are read
// token by token here; the frame lines are counted and parsed in parallel
// line-aligned chunks by io/bvh_motion.cpp.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <unordered_set>

#include "common/error.h"
#include "common/file_io.h"
#include "common/limits.h"
#include "common/parallel.h"
#include "common/text.h"
#include "io/bvh.h"
#include "io/bvh_motion.h"
#include "io/decimal.h"

namespace mp {
namespace {

using bvh_motion::is_space;

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  }
  return true;
}

bool parse_number(std::string_view token, double& value) { return parse_decimal(token, value); }

class Cursor {
 public:
  Cursor(std::string_view text, const std::string& source) : p_(text.data()), end_(text.data() + text.size()), source_(source) {}

  long line() const { return line_; }
  const std::string& source() const { return source_; }
  const char* position() const { return p_; }
  bool at_end() {
    skip_space();
    return p_ >= end_;
  }

  [[noreturn]] void error(const std::string& message) const { fail_at(source_, line_, message); }

  // Next whitespace-separated token, or empty at end of input.
  std::string_view token() {
    skip_space();
    const char* b = p_;
    while (p_ < end_ && !is_space(*p_) && *p_ != '\n') ++p_;
    return std::string_view(b, static_cast<size_t>(p_ - b));
  }

  // The rest of the current line, trimmed (joint names may contain spaces).
  std::string_view rest_of_line() {
    while (p_ < end_ && is_space(*p_)) ++p_;
    const char* b = p_;
    while (p_ < end_ && *p_ != '\n') ++p_;
    const char* e = p_;
    while (e > b && is_space(e[-1])) --e;
    return std::string_view(b, static_cast<size_t>(e - b));
  }

  std::string_view expect_token(const char* what) {
    std::string_view t = token();
    if (t.empty()) error(std::string("unexpected end of file, expected ") + what);
    return t;
  }

  void expect_keyword(const char* keyword) {
    std::string_view t = token();
    if (!iequals(t, keyword)) {
      error(std::string("expected '") + keyword + "', found " +
            (t.empty() ? std::string("end of file") : "'" + printable(t) + "'"));
    }
  }

  double expect_number(const char* what) {
    std::string_view t = expect_token(what);
    double v;
    if (!parse_number(t, v)) error(std::string("expected ") + what + " (a finite number), found '" + printable(t) + "'");
    return v;
  }

  void skip_space() {
    while (p_ < end_) {
      if (*p_ == '\n') {
        ++line_;
        ++p_;
      } else if (is_space(*p_)) {
        ++p_;
      } else {
        break;
      }
    }
  }

 private:
  const char* p_;
  const char* end_;
  const std::string& source_;
  long line_ = 1;
};

Channel parse_channel(Cursor& c) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  std::string_view t = c.expect_token("a channel name");
  for (int i = 0; i < 6; ++i) {
    if (iequals(t, names[i])) return static_cast<Channel>(i);
  }
  c.error("unknown channel '" + printable(t) +
          "', expected one of Xposition Yposition Zposition Xrotation Yrotation Zrotation");
}

Vec3 parse_offset(Cursor& c) {
  c.expect_keyword("OFFSET");
  Vec3 v;
  v.x() = c.expect_number("OFFSET x");
  v.y() = c.expect_number("OFFSET y");
  v.z() = c.expect_number("OFFSET z");
  return v;
}

// A joint name as read from the file: non-empty, valid UTF-8 (it becomes a
// Python string) and not seen before (`names`: a set, so that a file with
// many siblings stays linear).
std::string joint_name(Cursor& c, const char* keyword, std::unordered_set<std::string>& names) {
  const long line = c.line();
  std::string name(c.rest_of_line());
  if (name.empty()) fail_at(c.source(), line, std::string(keyword) + " without a name");
  if (!valid_utf8(name))
    fail_at(c.source(), line, "joint name '" + printable(name) +
                                  "' is not UTF-8 text (Latin-1 or another code page?): save the file as UTF-8 or ASCII");
  if (!names.insert(name).second) fail_at(c.source(), line, "duplicate joint name '" + name + "'");
  return name;
}

// Reads "{ OFFSET ... CHANNELS ... (JOINT ...)* (End Site {...})? }" after a
// joint's name. Recursion depth is bounded by the file's nesting.
void parse_joint_body(Cursor& c, Skeleton& skel, int self, int depth, std::unordered_set<std::string>& names) {
  if (depth > 512) c.error("hierarchy nested deeper than 512 joints");
  c.expect_keyword("{");
  skel.joints[self].offset = parse_offset(c);
  c.expect_keyword("CHANNELS");
  const double count = c.expect_number("the channel count");
  if (count < 0 || count > 6 || count != std::floor(count)) {
    c.error("channel count must be an integer from 0 to 6, found " + std::to_string(count));
  }
  for (int i = 0; i < static_cast<int>(count); ++i) {
    const Channel ch = parse_channel(c);
    for (Channel seen : skel.joints[self].channels) {
      if (seen == ch) c.error("channel " + std::string(channel_name(ch)) + " repeated in joint '" + skel.joints[self].name + "'");
    }
    skel.joints[self].channels.push_back(ch);
  }
  for (;;) {
    std::string_view t = c.token();
    if (t.empty()) c.error("unexpected end of file inside joint '" + skel.joints[self].name + "': missing '}'");
    if (t == "}") return;
    if (iequals(t, "MOTION") || iequals(t, "ROOT")) {
      c.error("unbalanced braces: found '" + printable(t) + "' inside joint '" + skel.joints[self].name +
              "' (a '}' is missing)");
    }
    if (iequals(t, "JOINT")) {
      if (static_cast<std::int64_t>(skel.joints.size()) >= limits::kMaxJoints)
        c.error("more than " + std::to_string(limits::kMaxJoints) + " joints (the limit of one skeleton)");
      Joint j;
      j.name = joint_name(c, "JOINT", names);
      j.parent = self;
      skel.joints.push_back(std::move(j));
      parse_joint_body(c, skel, skel.size() - 1, depth + 1, names);
    } else if (iequals(t, "End")) {
      c.expect_keyword("Site");
      c.expect_keyword("{");
      if (skel.joints[self].has_end_site) c.error("joint '" + skel.joints[self].name + "' has two End Sites");
      skel.joints[self].end_site = parse_offset(c);
      skel.joints[self].has_end_site = true;
      c.expect_keyword("}");
    } else {
      c.error("expected JOINT, End Site or '}' in joint '" + skel.joints[self].name + "', found '" + printable(t) + "'");
    }
  }
}

// Old Mac files end lines with a lone CR. Such text gets a copy in which a
// CR not followed by LF is a LF (CRLF stays: '\r' is whitespace), so line
// numbers and joint names come out as for any other file.
bool has_lone_cr(std::string_view text) {
  for (size_t at = text.find('\r'); at != std::string_view::npos; at = text.find('\r', at + 1))
    if (at + 1 == text.size() || text[at + 1] != '\n') return true;
  return false;
}

std::string lone_cr_to_lf(std::string_view text) {
  std::string out(text);
  for (size_t i = 0; i < out.size(); ++i)
    if (out[i] == '\r' && (i + 1 == out.size() || out[i + 1] != '\n')) out[i] = '\n';
  return out;
}

// UTF-16 text (a byte-order mark) cannot be read byte by byte: say so.
// NUL bytes near the start: UTF-16 without a mark, or not text at all.
void refuse_utf16(std::string_view text, const std::string& source) {
  if (text.size() >= 2 && ((text[0] == '\xFF' && text[1] == '\xFE') || (text[0] == '\xFE' && text[1] == '\xFF')))
    fail_at(source, 1, "the file is UTF-16 text (it starts with a UTF-16 byte-order mark); save it as UTF-8 or ASCII");
  if (text.substr(0, 64).find('\0') != std::string_view::npos)
    fail_at(source, 1, "the file contains NUL bytes: UTF-16 or binary data, not BVH text (save it as UTF-8 or ASCII)");
}

// HIERARCHY: the one ROOT and its joints, up to the MOTION keyword.
void parse_hierarchy(Cursor& c, Database& db) {
  c.expect_keyword("HIERARCHY");
  std::string_view t = c.token();
  if (!iequals(t, "ROOT")) {
    c.error(t.empty() ? "empty hierarchy: expected ROOT, found end of file"
                      : "empty hierarchy: expected ROOT, found '" + printable(t) + "'");
  }
  {
    std::unordered_set<std::string> names;
    Joint root;
    root.name = joint_name(c, "ROOT", names);
    db.skeleton.joints.push_back(root);
    parse_joint_body(c, db.skeleton, 0, 0, names);
  }
  t = c.token();
  if (iequals(t, "ROOT")) c.error("a second ROOT: files with several skeletons are not supported");
  if (t == "}") c.error("unbalanced braces: '}' without a matching '{'");
  if (!iequals(t, "MOTION")) {
    c.error(t.empty() ? "truncated file: expected MOTION after the hierarchy"
                      : "expected MOTION, found '" + printable(t) + "'");
  }
}

// "Frames: N" and "Frame Time: T", checked against the limits.
void parse_motion_header(Cursor& c, int& frames, double& frame_time) {
  c.expect_keyword("Frames:");
  const double frames_d = c.expect_number("the frame count after 'Frames:'");
  if (frames_d < 0 || frames_d != std::floor(frames_d)) {
    c.error("'Frames:' must be a non-negative integer, found " + std::to_string(frames_d));
  }
  if (frames_d > static_cast<double>(limits::kMaxFrames))
    c.error("'Frames: " + short_number(frames_d) + "' is more than the limit of " + std::to_string(limits::kMaxFrames) +
            " frames per file; split the take");
  frames = static_cast<int>(frames_d);
  if (frames == 0) c.error("the file has no frames ('Frames: 0')");
  c.expect_keyword("Frame");
  c.expect_keyword("Time:");
  frame_time = c.expect_number("the frame time in seconds after 'Frame Time:'");
  if (!(frame_time > 0.0)) c.error("frame time must be positive, found " + short_number(frame_time));
  if (!(frame_time >= limits::kMinFrameTime && frame_time <= limits::kMaxFrameTime))
    c.error("frame time " + short_number(frame_time) + " s is outside " + short_number(limits::kMinFrameTime) + " .. " +
            short_number(limits::kMaxFrameTime) + " s (" + short_number(1.0 / limits::kMinFrameTime) + " to " +
            short_number(1.0 / limits::kMaxFrameTime) + " frames per second)");
  if (!c.rest_of_line().empty()) c.error("unexpected text after the frame time (frame data must start on the next line)");
}

}  // namespace

Database parse_bvh(std::string_view text, const std::string& source, const BvhOptions& opt) {
  if (!(opt.scale > 0.0) || !std::isfinite(opt.scale)) fail(source + ": scale must be a positive finite number");
  if (opt.min_chunk_bytes < 1)
    fail(source + ": min_chunk_bytes must be at least 1 (frame-line bytes per reading thread), found " +
         std::to_string(opt.min_chunk_bytes));
  // A UTF-8 byte-order mark is harmless; skip it.
  if (text.size() >= 3 && std::memcmp(text.data(), "\xEF\xBB\xBF", 3) == 0) text.remove_prefix(3);
  refuse_utf16(text, source);
  std::string normalized;
  if (has_lone_cr(text)) {
    normalized = lone_cr_to_lf(text);
    text = normalized;
  }
  Cursor c(text, source);
  Database db;
  parse_hierarchy(c, db);
  int frames = 0;
  double frame_time = 0;
  parse_motion_header(c, frames, frame_time);
  const char* motion = c.position();
  const char* end = text.data() + text.size();
  const int threads = bvh_motion::motion_threads(opt, static_cast<size_t>(end - motion));
  const int parts = bvh_motion::motion_chunks(threads, opt, static_cast<size_t>(end - motion));
  const std::vector<bvh_motion::Chunk> chunks =
      bvh_motion::locate_frame_lines(motion, end, c.line(), frames, parts, source, threads);

  std::vector<bvh_motion::ChannelSlot> slots;
  for (int j = 0; j < db.skeleton.size(); ++j) {
    for (Channel ch : db.skeleton.joints[j].channels) slots.push_back({j, ch});
  }
  db.skeleton.scale(opt.scale);
  for (const Joint& j : db.skeleton.joints) {
    if (!j.offset.allFinite() || !j.end_site.allFinite()) fail(source + ": OFFSET of joint '" + j.name + "' overflows at scale " + std::to_string(opt.scale));
  }
  check_database_size(static_cast<std::int64_t>(frames), db.skeleton.size(), source);
  db.fps = 1.0 / frame_time;
  db.position_mode = opt.position_mode;
  bvh_motion::allocate_frames(db, frames, threads);
  db.takes.push_back({source, 0, frames});
  bvh_motion::parse_frame_lines(chunks, slots, opt, source, db, threads);
  return db;
}

Database read_bvh(const std::string& path, const BvhOptions& options) {
  const int threads = thread_count(options.threads);
  const FileBytes text = read_file_parallel(path, threads);
  return parse_bvh(text.view(), path, options);
}

}  // namespace mp
