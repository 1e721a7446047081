#include "motion/database.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "common/limits.h"
#include "common/parallel.h"
#include "common/text.h"

namespace mp {

namespace {

// BVH files write the frame time with 5-7 digits (0.0083333, 0.008333 and
// 0.016667 all mean 1/120 or 1/60 s), so their frame rates are off the
// nominal ones by up to ~5e-5. Ratios within this relative tolerance of an
// integer n (or 1/n) are taken as exactly n (1/n): 120 -> 30 then picks
// every 4th source frame instead of drifting by a frame per ~6 minutes.
constexpr double kRateTolerance = 1e-4;

double snapped_rate_ratio(double ratio) {
  const double n = std::round(ratio);
  if (n >= 1.0 && std::abs(ratio - n) <= kRateTolerance * ratio) return n;
  const double inv = std::round(1.0 / ratio);
  if (inv >= 1.0 && std::abs(1.0 / ratio - inv) <= kRateTolerance / ratio) return 1.0 / inv;
  return ratio;
}

}  // namespace

bool same_frame_rate(double a, double b) { return std::abs(a - b) <= kRateTolerance * std::max(a, b); }

void Database::resize_frames(int frames) {
  rotations.resize(static_cast<size_t>(frames) * joint_count() * 4);
  translations.resize(static_cast<size_t>(frames) * joint_count() * 3);
}

int Database::take_of(int frame) const {
  auto it = std::upper_bound(takes.begin(), takes.end(), frame,
                             [](int f, const Take& t) { return f < t.first_frame; });
  require(it != takes.begin() && frame < frame_count(), "frame " + std::to_string(frame) + " out of range");
  return static_cast<int>(it - takes.begin()) - 1;
}

void Database::append(const Database& other) {
  if (joint_count() == 0 && takes.empty()) {
    *this = other;
    return;
  }
  const std::string where = other.takes.empty() ? std::string("<database>") : other.takes.front().source;
  if (!skeleton.same_topology(other.skeleton)) {
    fail(where + ": skeleton differs from '" + (takes.empty() ? "" : takes.front().source) +
         "' (joint names, hierarchy or channels); load different skeletons separately and retarget");
  }
  if (!same_frame_rate(fps, other.fps)) {
    fail(where + ": frame rate " + std::to_string(other.fps) + " fps differs from " + std::to_string(fps) +
         " fps of the database; resample first");
  }
  const int base = frame_count();
  rotations.insert(rotations.end(), other.rotations.begin(), other.rotations.end());
  translations.insert(translations.end(), other.translations.begin(), other.translations.end());
  for (Take t : other.takes) {
    t.first_frame += base;
    takes.push_back(t);
  }
}

void Database::scale(double factor) {
  require(std::isfinite(factor) && factor > 0.0, "scale must be a positive finite number");
  skeleton.scale(factor);
  for (double& v : translations) v *= factor;
}

void Database::validate() const {
  skeleton.validate();
  require(fps > 0.0 && std::isfinite(fps), "frame rate must be positive");
  const size_t frames = static_cast<size_t>(frame_count());
  require(rotations.size() == frames * joint_count() * 4, "rotation buffer size mismatch");
  require(translations.size() == frames * joint_count() * 3, "translation buffer size mismatch");
  int next = 0;
  for (const Take& t : takes) {
    require(t.first_frame == next && t.frame_count > 0, "take frame ranges must be contiguous and non-empty");
    next += t.frame_count;
  }
  require(next == frame_count(), "takes do not cover all frames");
  // Plain loops: require() would build a message string per value.
  for (double v : rotations) {
    if (!std::isfinite(v)) fail("non-finite rotation value");
  }
  for (double v : translations) {
    if (!std::isfinite(v)) fail("non-finite translation value");
  }
}

void forward_kinematics(const Database& db, int frame, bool to_z_up, double* world_positions,
                        double* world_rotations) {
  const int n = db.joint_count();
  const Quat base = to_z_up ? y_up_to_z_up() : Quat::Identity();
  std::vector<Quat> rot(n);
  std::vector<Vec3> pos(n);
  for (int j = 0; j < n; ++j) {
    const Quat local = load_quat(db.rotation(frame, j));
    const Vec3 t = load_vec3(db.translation(frame, j));
    const int p = db.skeleton.joints[j].parent;
    if (p < 0) {
      pos[j] = base * t;
      rot[j] = base * local;
    } else {
      pos[j] = pos[p] + rot[p] * t;
      rot[j] = rot[p] * local;
    }
    if (world_positions) store_vec3(pos[j], world_positions + 3 * j);
    if (world_rotations) store_quat(rot[j].normalized(), world_rotations + 4 * j);
  }
}

void forward_kinematics_all(const Database& db, bool to_z_up, double* world_positions,
                            double* world_rotations) {
  const int frames = db.frame_count();
  const int n = db.joint_count();
  const int threads = std::min(thread_count(0), frames / 256 + 1);
  auto work = [&](int begin, int end) {
    for (int f = begin; f < end; ++f) {
      forward_kinematics(db, f, to_z_up, world_positions ? world_positions + static_cast<size_t>(f) * n * 3 : nullptr,
                         world_rotations ? world_rotations + static_cast<size_t>(f) * n * 4 : nullptr);
    }
  };
  parallel_chunks(static_cast<size_t>(frames), threads, [&](int, size_t begin, size_t end) {
    work(static_cast<int>(begin), static_cast<int>(end));
  });
}

void check_database_size(std::int64_t frames, std::int64_t joints, const std::string& source) {
  // Both factors are bounded first, so the product cannot overflow.
  if (frames > limits::kMaxFrames || joints > limits::kMaxJoints || frames * joints > limits::kMaxJointFrames)
    fail(source + ": " + std::to_string(frames) + " frames x " + std::to_string(joints) + " joints = " +
         std::to_string(frames * joints) + " joint poses, more than the limit of " +
         std::to_string(limits::kMaxJointFrames) + " in one database; load fewer or shorter takes or a lower frame rate");
}

Database resample(const Database& db, double target_fps) {
  if (!(std::isfinite(target_fps) && target_fps > 0.0 && target_fps <= limits::kMaxFps))
    fail("resample: target frame rate " + short_number(target_fps) + " must be positive and at most " +
         short_number(limits::kMaxFps) + " fps");
  Database out;
  out.skeleton = db.skeleton;
  out.fps = target_fps;
  out.position_mode = db.position_mode;
  const int n = db.joint_count();
  const double ratio = snapped_rate_ratio(db.fps / target_fps);  // source frames per output frame
  std::vector<int> counts;
  std::int64_t total = 0;
  for (const Take& t : db.takes) {
    // Last output frame must not pass the take's last source frame (small
    // epsilon so that 120 -> 30 with 4k+1 frames keeps its last frame).
    const double c = std::floor((t.frame_count - 1) / ratio + 1e-9) + 1;
    // Bounded in floating point before any integer conversion or allocation.
    if (!(c <= static_cast<double>(limits::kMaxFrames)) || total + static_cast<std::int64_t>(c) > limits::kMaxFrames)
      fail(t.source + ": resampling to " + short_number(target_fps) + " fps gives more than the limit of " +
           std::to_string(limits::kMaxFrames) + " frames; choose a lower frame rate");
    counts.push_back(static_cast<int>(c));
    total += counts.back();
  }
  check_database_size(total, n, (db.takes.empty() ? std::string("database") : db.takes.front().source) +
                                    " resampled to " + short_number(target_fps) + " fps");
  out.resize_frames(static_cast<int>(total));
  int next = 0;
  for (size_t ti = 0; ti < db.takes.size(); ++ti) {
    const Take& t = db.takes[ti];
    Take nt{t.source, next, counts[ti]};
    for (int k = 0; k < counts[ti]; ++k) {
      const double s = k * ratio;
      int i0 = static_cast<int>(std::floor(s + 1e-9));
      i0 = std::min(i0, t.frame_count - 1);
      double a = s - i0;
      if (a < 1e-9) a = 0.0;
      const int i1 = std::min(i0 + 1, t.frame_count - 1);
      const int f0 = t.first_frame + i0, f1 = t.first_frame + i1, fo = next + k;
      for (int j = 0; j < n; ++j) {
        if (a == 0.0) {
          std::copy_n(db.rotation(f0, j), 4, out.rotation(fo, j));
          std::copy_n(db.translation(f0, j), 3, out.translation(fo, j));
        } else {
          store_quat(slerp_shortest(load_quat(db.rotation(f0, j)), load_quat(db.rotation(f1, j)), a),
                     out.rotation(fo, j));
          const Vec3 p = (1.0 - a) * load_vec3(db.translation(f0, j)) + a * load_vec3(db.translation(f1, j));
          store_vec3(p, out.translation(fo, j));
        }
      }
    }
    out.takes.push_back(nt);
    next += counts[ti];
  }
  return out;
}

Database rest_database(const Skeleton& skeleton, double fps) {
  Database d;
  d.skeleton = skeleton;
  d.fps = fps;
  d.resize_frames(1);
  for (int j = 0; j < skeleton.size(); ++j) {
    store_quat(Quat::Identity(), d.rotation(0, j));
    store_vec3(skeleton.joints[static_cast<size_t>(j)].offset, d.translation(0, j));
  }
  d.takes.push_back({"<rest>", 0, 1});
  return d;
}

}  // namespace mp
