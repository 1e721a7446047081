#pragma once
// The decaying rotation offsets of pose synthesis (crowd_synthesis.cpp)
// applied to the source rotations of one frame: per blended joint j,
//   out_j = normalized(exp(off_j) * src_j), kept in prev_j's hemisphere.
//
// This is the hottest loop of a posed character (every joint, every frame
// an offset decays), so it runs four joints at a time on SSE where the
// machine has it. Every operation is the scalar one lane by lane, in the
// same order (IEEE add, multiply, divide and square root are exactly
// rounded whatever the vector width; sin and cos are the C library's
// scalar calls): the output is bit for bit that of the scalar loop, which
// stays as the fallback, for the joints left over, and for targets whose
// compiler may fuse multiply-adds (there the scalar rounding is its choice).
#include <cstdint>

namespace mp::rt {

// joints: indices of the blended joints (count of them); src, out: J x 4
// rotations (w, x, y, z); off: J x 3 rotation vectors, readable one float
// past off[3 * j + 2] for every listed j; prev: J x 4 or null (no
// hemisphere to keep). out[4j..4j+3] is written for the listed joints only.
void blend_offsets(const std::int32_t* joints, int count, const float* src, const float* off, const float* prev,
                   float* out);

// The listed joints without an offset: out_j = src_j, kept in prev_j's
// hemisphere (prev null: copied).
void keep_sources(const std::int32_t* joints, int count, const float* src, const float* prev, float* out);

// One joint, the scalar reference (the same arithmetic as blend_offsets).
void blend_offset_joint(int j, const float* src, const float* off, const float* prev, float* out);

}  // namespace mp::rt
