#include "retarget/foot_contacts.h"

#include <algorithm>
#include <cmath>

namespace mp {

namespace {

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = static_cast<size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

Vec3 at(const double* positions, int joints, int f, int j) {
  return load_vec3(positions + (static_cast<size_t>(f) * joints + j) * 3);
}

double horizontal_speed(const double* positions, int frames, int joints, int f, int j, double fps, int up) {
  const int a = std::max(0, f - 1), b = std::min(frames - 1, f + 1);
  if (a == b) return 0.0;
  Vec3 d = at(positions, joints, b, j) - at(positions, joints, a, j);
  d[up] = 0.0;
  return d.norm() * fps / (b - a);
}

}  // namespace

double detect_floor(const double* positions, int frames, int joints, const std::vector<int>& foot_points,
                    double fps, double leg_length, int up) {
  if (frames <= 0) return 0.0;
  std::vector<double> lowest(frames), slow_heights;
  std::vector<double> speed_of_lowest(frames);
  for (int f = 0; f < frames; ++f) {
    double lo = INFINITY, sp = 0.0;
    for (int j : foot_points) {
      const double h = at(positions, joints, f, j)[up];
      if (h < lo) {
        lo = h;
        sp = horizontal_speed(positions, frames, joints, f, j, fps, up);
      }
    }
    lowest[f] = lo;
    speed_of_lowest[f] = sp;
  }
  const double p10 = percentile(lowest, 0.10);
  const double near = p10 + 0.05 * leg_length;
  for (int f = 0; f < frames; ++f) {
    if (lowest[f] <= near && speed_of_lowest[f] < 0.5 * leg_length) slow_heights.push_back(lowest[f]);
  }
  if (slow_heights.size() >= 3) return percentile(slow_heights, 0.5);
  return percentile(lowest, 0.05);
}

std::vector<std::uint8_t> foot_contacts(const double* positions, int frames, int joints, int ankle, double floor,
                                        double fps, double leg_length, const ContactOptions& o, int up) {
  std::vector<std::uint8_t> flags(frames, 0);
  if (frames <= 0) return flags;
  std::vector<double> heights(frames);
  for (int f = 0; f < frames; ++f) heights[f] = at(positions, joints, f, ankle)[up] - floor;
  const double standing = percentile(heights, 0.10);
  for (int f = 0; f < frames; ++f) {
    const bool low = heights[f] <= standing + o.height_tolerance * leg_length;
    const bool slow = horizontal_speed(positions, frames, joints, f, ankle, fps, up) < o.speed_threshold * leg_length;
    flags[f] = low && slow;
  }
  const int min_frames = std::max(1, static_cast<int>(std::ceil(o.min_duration * fps - 1e-9)));
  for (const auto& [a, b] : contact_intervals(flags)) {
    if (b - a + 1 < min_frames) std::fill(flags.begin() + a, flags.begin() + b + 1, 0);
  }
  return flags;
}

std::vector<std::pair<int, int>> contact_intervals(const std::vector<std::uint8_t>& flags) {
  std::vector<std::pair<int, int>> out;
  const int n = static_cast<int>(flags.size());
  for (int f = 0; f < n;) {
    if (!flags[f]) {
      ++f;
      continue;
    }
    int e = f;
    while (e + 1 < n && flags[e + 1]) ++e;
    out.emplace_back(f, e);
    f = e + 1;
  }
  return out;
}

}  // namespace mp
