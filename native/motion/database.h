#pragma once
// A motion database: one skeleton, one frame rate, and the frames of one or
// more takes concatenated. Frame data are structure-of-arrays in contiguous
// buffers so that NumPy (and Eigen) can view them without copies:
//   rotations    frames x joints x 4  (w, x, y, z) local, parent-relative
//   translations frames x joints x 3  local translation of each joint in its
//                                     parent's frame (= OFFSET unless the
//                                     joint has position channels)
// Axes and units are the file's own (BVH is usually Y-up) times `scale`; see
// docs/conventions.md. World-space queries convert to Blender's Z-up.
#include <cstdint>
#include <string>
#include <vector>

#include "motion/skeleton.h"

namespace mp {

// How BVH position channels relate to OFFSET (docs/conventions.md lists
// which exporters need which).
enum class PositionMode : std::uint8_t {
  Replace,  // channels replace OFFSET (Blender's importer; Bandai Namco, CMU cgspeed)
  Add,      // channels are added to OFFSET (iClone CC conversions)
};

struct Take {
  std::string source;     // file the take came from
  int first_frame = 0;    // index of its first frame in the database
  int frame_count = 0;
};

class Database {
 public:
  Skeleton skeleton;
  double fps = 0.0;
  PositionMode position_mode = PositionMode::Replace;
  std::vector<Take> takes;
  std::vector<double> rotations;     // frame_count * joints * 4
  std::vector<double> translations;  // frame_count * joints * 3

  int frame_count() const { return joint_count() ? static_cast<int>(rotations.size() / (4 * joint_count())) : 0; }
  int joint_count() const { return skeleton.size(); }
  double frame_time() const { return 1.0 / fps; }

  double* rotation(int frame, int joint) { return &rotations[(static_cast<size_t>(frame) * joint_count() + joint) * 4]; }
  const double* rotation(int frame, int joint) const {
    return &rotations[(static_cast<size_t>(frame) * joint_count() + joint) * 4];
  }
  double* translation(int frame, int joint) {
    return &translations[(static_cast<size_t>(frame) * joint_count() + joint) * 3];
  }
  const double* translation(int frame, int joint) const {
    return &translations[(static_cast<size_t>(frame) * joint_count() + joint) * 3];
  }

  // Resize frame buffers (contents unspecified).
  void resize_frames(int frames);

  // Index of the take holding `frame`.
  int take_of(int frame) const;

  // Append all takes of `other`. Requires the same joint names, parents and
  // channel layout, and the same frame rate; throws mp::Error otherwise.
  // Rest offsets may differ between takes: each frame keeps its own
  // translations, so FK of every take stays exact.
  void append(const Database& other);

  // Uniform scale of every length (offsets, translations): e.g. 0.01 for
  // centimetres to metres.
  void scale(double factor);

  // Throws mp::Error if sizes are inconsistent or any value is not finite.
  void validate() const;
};

// One frame of `skeleton` in its rest pose (identity rotations, translations
// = offsets) at `fps`, as take "<rest>": lets a skeleton be written as BVH.
Database rest_database(const Skeleton& skeleton, double fps = 30.0);

// True when two frame rates agree within the precision BVH frame times are
// written with (relative 1e-4: 0.0083333 s and 0.008333 s are both 120 fps).
bool same_frame_rate(double a, double b);

// Forward kinematics of one frame. Outputs (joints x 3 / joints x 4) are in
// Blender's world axes (Z-up) when `to_z_up`, else in the file's axes.
void forward_kinematics(const Database& db, int frame, bool to_z_up, double* world_positions,
                        double* world_rotations);

// FK of every frame: frames x joints x 3 positions and (optionally, may be
// null) frames x joints x 4 rotations. Multi-threaded over frames.
void forward_kinematics_all(const Database& db, bool to_z_up, double* world_positions,
                            double* world_rotations);

// Resample every take to `target_fps`: rotations by shortest-arc slerp,
// translations linearly. Output frame k of a take sits at time k / target_fps
// from the take's start; takes keep at least one frame. Resampling to the same
// rate returns an exact copy, and an integer ratio (120 -> 30) picks source
// frames exactly; rates within 1e-4 of such a ratio count as exact (a file's
// 0.0083333 s frame time is 120 fps).
Database resample(const Database& db, double target_fps);

// Throws mp::Error naming `source` when a database of `frames` x `joints`
// would pass limits::kMaxJointFrames (common/limits.h); call before allocating.
void check_database_size(std::int64_t frames, std::int64_t joints, const std::string& source);

}  // namespace mp
