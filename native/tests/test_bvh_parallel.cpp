// The BVH reader's parallel MOTION pass (io/bvh_motion.cpp) against its
// sequential reading (threads = 1): the same bits on every shared file and
// on generated files, and the same error, at the line a plain line count
// names, on generated hostile files (a bad line in the middle, at chunk
// boundaries, two bad lines, lying frame counts, blank lines, CRLF).
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "bvh_two_joints.h"
#include "check.h"
#include "common/error.h"
#include "common/file_io.h"
#include "io/bvh.h"
#include "io/bvh_motion.h"
#include "mocap_dir.h"

using namespace mp;

namespace {

const int kThreadCounts[] = {2, 3, 5, 16};

const std::string& kHeader = mp_test::kTwoJointHierarchy;  // lines 1-16
const long kFirstFrameLine = 19;  // after "Frames:" and "Frame Time:"

BvhOptions with_threads(int threads, std::int64_t min_chunk_bytes = BvhOptions{}.min_chunk_bytes) {
  BvhOptions o;
  o.threads = threads;
  o.min_chunk_bytes = min_chunk_bytes;
  return o;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

bool same_database(const Database& a, const Database& b) {
  return a.frame_count() == b.frame_count() && a.joint_count() == b.joint_count() && a.fps == b.fps &&
         same_bits(a.rotations, b.rotations) && same_bits(a.translations, b.translations);
}

// The message parse_bvh throws, or "" when it parses.
std::string error_of(const std::string& text, const BvhOptions& options) {
  try {
    parse_bvh(text, "t.bvh", options);
  } catch (const Error& e) {
    return e.what();
  }
  return {};
}
std::string error_of(const std::string& text, int threads) { return error_of(text, with_threads(threads)); }

// One varied frame line (9 values), `frame` as a seed.
std::string frame_line(int frame) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%.6f %.4f -%.5f %.6f %.3f %.6f %.2f -0.000000 %.7f", frame * 0.37, 90.0 + frame % 7,
                frame * 0.011, (frame * 37 % 3600) * 0.1 - 180.0, (frame % 90) * 1.5, frame * 1e-3, frame % 360 * 1.0,
                (frame * 13 % 1000) * 0.0123);
  return buf;
}

// A file of `frames` frame lines declaring `declared`; lines[i] replaces
// frame line i when given; `blank_every` > 0 puts a whitespace-only line
// after every so many frames; `eol` ends every line.
struct Generated {
  int frames = 20000;
  int declared = 20000;
  int blank_every = 0;
  std::string eol = "\n";
  bool final_eol = true;
  std::vector<std::pair<int, std::string>> lines;  // frame index -> replacement text
};

std::string generate(const Generated& g) {
  std::string t = kHeader;
  t += "Frames: " + std::to_string(g.declared) + "\nFrame Time: 0.033333\n";
  for (int f = 0; f < g.frames; ++f) {
    std::string line = frame_line(f);
    for (const auto& [at, text] : g.lines)
      if (at == f) line = text;
    t += line;
    if (f + 1 < g.frames || g.final_eol) t += g.eol;
    if (g.blank_every > 0 && f % g.blank_every == g.blank_every - 1 && f + 1 < g.frames) t += " \t" + g.eol;
  }
  return t;
}

// The line number of frame line `frame` of generate(g), counted directly.
long line_of_frame(const Generated& g, int frame) {
  const long blanks = g.blank_every > 0 ? frame / g.blank_every : 0;
  return kFirstFrameLine + frame + blanks;
}

// Sequential and every parallel reading of `text` agree: both parse to the
// same bits, or both fail with the same message.
void expect_same_reading(const std::string& text, const char* file, int at) {
  std::string one_error;
  Database one;
  try {
    one = parse_bvh(text, "t.bvh", with_threads(1));
  } catch (const Error& e) {
    one_error = e.what();
  }
  for (int threads : kThreadCounts) {
    if (!one_error.empty()) {
      const std::string many = error_of(text, threads);
      if (many != one_error)
        mp_test::report(file, at, std::to_string(threads) + " threads: '" + many + "' vs one thread: '" + one_error + "'");
    } else if (!same_database(parse_bvh(text, "t.bvh", with_threads(threads)), one)) {
      mp_test::report(file, at, std::to_string(threads) + " threads read other bits than one thread");
    }
  }
}
#define EXPECT_SAME_READING(text) expect_same_reading(text, __FILE__, __LINE__)

// The error of one thread starts with "t.bvh:LINE:" and contains `what`.
void expect_error_at(const std::string& text, long line, const std::string& what, const char* file, int at) {
  const std::string msg = error_of(text, 1);
  const std::string prefix = "t.bvh:" + std::to_string(line) + ":";
  if (msg.rfind(prefix, 0) != 0 || msg.find(what) == std::string::npos)
    mp_test::report(file, at, "message '" + msg + "', expected '" + prefix + " ..." + what + "'");
  expect_same_reading(text, file, at);
}
#define EXPECT_ERROR_AT(text, line, what) expect_error_at(text, line, what, __FILE__, __LINE__)

// The frame indices where generate(g)'s chunks begin at `threads` threads.
std::vector<int> chunk_first_frames(const std::string& text, int frames, int threads) {
  const size_t motion = text.find("Frame Time:");
  const char* begin = text.data() + text.find('\n', motion);
  const int parts = bvh_motion::motion_threads(with_threads(threads), static_cast<size_t>(text.data() + text.size() - begin));
  std::vector<int> firsts;
  for (const bvh_motion::Chunk& c :
       bvh_motion::locate_frame_lines(begin, text.data() + text.size(), kFirstFrameLine - 1, frames, parts, "t.bvh"))
    firsts.push_back(static_cast<int>(c.first_frame));
  return firsts;
}

}  // namespace

TEST(generated_files_read_the_same_bits_at_any_thread_count) {
  Generated g;
  const std::string plain = generate(g);
  CHECK(chunk_first_frames(plain, g.frames, 16).size() > 4);  // the text really is cut into chunks
  EXPECT_SAME_READING(plain);
  g.blank_every = 97;
  EXPECT_SAME_READING(generate(g));
  g.eol = "\r\n";
  g.final_eol = false;
  EXPECT_SAME_READING(generate(g));
  g.eol = "\r";  // old Mac line ends
  EXPECT_SAME_READING(generate(g));
  // Whitespace-only lines add line numbers, not frames.
  CHECK(parse_bvh(generate(g), "t.bvh").frame_count() == g.frames);
}

TEST(bad_line_anywhere_gives_the_sequential_error) {
  Generated g;
  g.blank_every = 50;
  const std::vector<int> firsts = chunk_first_frames(generate(g), g.frames, 16);
  std::vector<int> where = {0, 1, g.frames / 3, g.frames / 2, g.frames - 1};
  for (int f : firsts) {  // first and last lines of every chunk
    where.push_back(f);
    if (f > 0) where.push_back(f - 1);
  }
  for (int f : where) {
    Generated bad = g;
    bad.lines = {{f, "1 2 x3 4 5 6 7 8 9"}};
    EXPECT_ERROR_AT(generate(bad), line_of_frame(g, f), "found 'x3'");
    bad.lines = {{f, "1 2 3 4 5 6 7 8"}};
    EXPECT_ERROR_AT(generate(bad), line_of_frame(g, f), "expected 9 values (one per channel), found 8");
    bad.lines = {{f, "1e308 2 3 4 5 6 7 8 9"}};
    BvhOptions big;
    big.scale = 10.0;
    try {
      parse_bvh(generate(bad), "t.bvh", big);
      CHECK(false);
    } catch (const Error& e) {
      CHECK(std::string(e.what()).rfind("t.bvh:" + std::to_string(line_of_frame(g, f)) + ":", 0) == 0);
    }
  }
}

TEST(two_bad_lines_in_different_chunks_report_the_earlier) {
  Generated g;
  g.lines = {{g.frames / 4, "1 2 3 4 5 6 7 8 nan"}, {g.frames * 3 / 4, "1 2 3"}};
  EXPECT_ERROR_AT(generate(g), line_of_frame(g, g.frames / 4), "finite number");
  g.lines = {{g.frames / 4, "1 2 3"}, {g.frames * 3 / 4, "1 2 3 4 5 6 7 8 nan"}};
  EXPECT_ERROR_AT(generate(g), line_of_frame(g, g.frames / 4), "found 3");
}

TEST(lying_frame_counts_give_the_sequential_error) {
  Generated g;
  g.blank_every = 33;
  // Fewer declared than present: the first line past the count is named,
  // even when a bad line follows it.
  for (int declared : {1, 500, g.frames / 2, g.frames - 1}) {
    Generated lie = g;
    lie.declared = declared;
    lie.lines = {{g.frames - 1, "bad"}};
    EXPECT_ERROR_AT(generate(lie), line_of_frame(g, declared), "'Frames: " + std::to_string(declared) + "' but more motion data follows");
  }
  // More declared than present: the message counts the lines and names the last line.
  Generated lie = g;
  lie.declared = g.frames + 1;
  lie.lines = {{g.frames / 2, "bad"}};  // the count is checked before any value
  EXPECT_ERROR_AT(generate(lie), line_of_frame(g, g.frames - 1) + 1,
                  "'Frames: " + std::to_string(g.frames + 1) + "' but only " + std::to_string(g.frames) + " frame lines");
}

TEST(every_shared_file_reads_the_same_bits_at_any_thread_count) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(mocap_dir())) {
    std::fprintf(stderr, "  (skipped: no shared mocap at %s)\n", mocap_dir().c_str());
    return;
  }
  int files = 0, chunked = 0, differing = 0;
  for (const auto& e : fs::recursive_directory_iterator(mocap_dir())) {
    if (!e.is_regular_file() || e.path().extension() != ".bvh") continue;
    const std::string text = read_file(e.path().string());
    const Database one = parse_bvh(text, e.path().string(), with_threads(1));
    for (int threads : kThreadCounts) {
      if (!same_database(parse_bvh(text, e.path().string(), with_threads(threads)), one) && ++differing <= 5)
        mp_test::report(__FILE__, __LINE__, e.path().string() + ": " + std::to_string(threads) + " threads differ");
    }
    chunked += bvh_motion::motion_threads(with_threads(16), text.size()) > 1;
    ++files;
  }
  std::fprintf(stderr, "  %d files, %d of them read in several chunks\n", files, chunked);
  CHECK(files > 0 && chunked > 0);
  CHECK(differing == 0);
}

// Small chunks (a reader parameter, not process state) put the parallel
// path within reach of short texts: every chunk size from a few bytes to
// the whole text, at several thread counts, reads the bits of one chunk,
// and a bad line anywhere gives the one-chunk message.
TEST(small_chunks_read_short_texts_like_one_chunk) {
  Generated g;
  g.frames = g.declared = 12;
  g.blank_every = 5;
  const std::string text = generate(g);
  const Database one = parse_bvh(text, "t.bvh", with_threads(1));
  const size_t motion_bytes = text.size() - text.find('\n', text.find("Frame Time:"));
  CHECK(bvh_motion::motion_threads(with_threads(16), motion_bytes) == 1);  // the default: one chunk
  int several = 0;
  for (std::int64_t min_chunk : {1, 2, 7, 40, 100, 1000}) {
    for (int threads : kThreadCounts) {
      const BvhOptions o = with_threads(threads, min_chunk);
      several += bvh_motion::motion_threads(o, motion_bytes) > 1;
      CHECK(same_database(parse_bvh(text, "t.bvh", o), one));
      for (int f : {0, 4, 5, 11}) {
        Generated bad = g;
        bad.lines = {{f, "1 2 3 4 5 6 7 8 9x"}};
        const std::string bad_text = generate(bad);
        CHECK(error_of(bad_text, o) == error_of(bad_text, 1));
        CHECK(!error_of(bad_text, 1).empty());
      }
    }
  }
  CHECK(several >= 16);  // most settings really cut the text
  CHECK(error_of(text, with_threads(2, 0)).find("min_chunk_bytes must be at least 1") != std::string::npos);
}
