#pragma once
// Quaternion arithmetic over whole arrays (n quaternions (w, x, y, z), n
// vectors, n row-major 3x3 matrices, each contiguous): what turning a crowd
// or a take into Blender pose-bone channels needs at once. The Python side
// (motionpatch.pose_math) calls these and keeps no copy of its own. Outputs
// may be the inputs (each element is read before it is written).
#include <cstdint>

namespace mp {

// out[i] = a[i] * b[i], the Hamilton product (b's rotation first, then a's).
void quat_multiply_n(const double* a, const double* b, double* out, std::int64_t n);

// out[i] = v[i] turned by the unit quaternion q[i].
void quat_rotate_n(const double* q, const double* v, double* out, std::int64_t n);

// m[i] = the rotation matrix of the unit quaternion q[i] (row-major 3x3,
// acting on column vectors).
void quat_to_matrix_n(const double* q, double* m, std::int64_t n);

// q[i] = the unit quaternion of the rotation matrix m[i], w >= 0 (input a
// little off orthonormal, as float32 bone matrices are, is normalised).
void quat_from_matrix_n(const double* m, double* q, std::int64_t n);

// q: steps x count quaternions (step-major). Flips signs along the steps so
// consecutive ones have a non-negative dot product: linear interpolation
// between keys then never takes the long way round. In place.
void quat_make_continuous(double* q, std::int64_t steps, std::int64_t count);

// Blender pose-bone rotations from local joint rotations, as its BVH
// importer computes them: out = r^-1 * local * r per joint, r the rotation
// of the joint's rest matrix. local, out: n x joints quaternions; rest:
// joints row-major 3x3 matrices (Bone.matrix_local's 3x3 in file axes).
void pose_rotations_n(const double* local, const double* rest, double* out, std::int64_t n, std::int64_t joints);

}  // namespace mp
