#pragma once
// The MOTION section of a BVH file after its header: the frame lines, split
// into line-aligned chunks that are counted and then parsed in parallel
// (several chunks per thread, each thread taking the next one free). Used by io/bvh_reader.cpp only. Both passes give
// the errors, and the first error in file order, that reading the lines one
// by one would give; the values do not depend on the thread count.
#include <cstdint>
#include <string>
#include <vector>

#include "io/bvh.h"

namespace mp::bvh_motion {

// BVH whitespace within a line ('\n' ends lines and is handled apart).
inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

// A line-aligned piece [begin, end) of the MOTION text: it starts at a line
// start and ends after a '\n' (or at the end of the text).
struct Chunk {
  const char* begin = nullptr;
  const char* end = nullptr;
  long first_line = 0;            // line number of `begin`
  std::int64_t first_frame = 0;   // frame index of the chunk's first frame line
  std::int64_t frame_lines = 0;   // non-blank lines starting in the chunk
  std::int64_t newlines = 0;
};

// Each channel value of a frame line, in file order.
struct ChannelSlot {
  int joint;
  Channel channel;
};

// How many threads read `bytes` of frame lines: opt.threads (0 = all
// hardware threads), no more than one per opt.min_chunk_bytes and at most
// 256.
int motion_threads(const BvhOptions& opt, std::size_t bytes);

// How many chunks `threads` threads read `bytes` of frame lines in: one
// for one thread, else 16 per thread but none under opt.min_chunk_bytes.
int motion_chunks(int threads, const BvhOptions& opt, std::size_t bytes);

// The frame lines of [begin, end) (line `first_line` at `begin`) split into
// `parts` chunks and counted on `threads` threads (0: one per chunk); fails
// (mp::Error at the line) unless there are exactly `frames` of them.
// Allocates nothing per frame.
std::vector<Chunk> locate_frame_lines(const char* begin, const char* end, long first_line, int frames, int parts,
                                      const std::string& source, int threads = 0);

// db.resize_frames(frames), the rotations and the translations zeroed on two
// threads when `threads` > 1 (the zeroing and its page faults were the
// largest serial step of a parallel read).
void allocate_frames(Database& db, int frames, int threads);

// Parses every chunk's frame lines into db (skeleton scaled, frames sized)
// on `threads` threads (0: one per chunk); the earliest bad line is reported.
void parse_frame_lines(const std::vector<Chunk>& chunks, const std::vector<ChannelSlot>& slots, const BvhOptions& opt,
                       const std::string& source, Database& db, int threads = 0);

}  // namespace mp::bvh_motion
