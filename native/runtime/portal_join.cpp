#include "runtime/portal_join.h"

#include <cmath>
#include <unordered_map>

namespace mp {

namespace {

// Copies are exact; the tolerances only absorb float round trips.
constexpr float kAlongTolerance = 1e-4f;   // [m]
constexpr float kHeadingTolerance = 1e-3f;  // [rad]

// The coordinate along a side (the one both cells see alike).
float along(Side s, const Portal& p) { return s == Side::East || s == Side::West ? p.y : p.x; }

float heading_gap(float a, float b) {
  const double d = std::remainder(static_cast<double>(a) - static_cast<double>(b), 2 * 3.14159265358979323846);
  return static_cast<float>(std::fabs(d));
}

}  // namespace

PortalJoin join_portals(const Patch& from, Side side, const Patch& to) {
  const Side in = opposite(side);
  std::unordered_map<std::int32_t, std::vector<std::int32_t>> by_frame;  // the entries of `to` on side `in`
  for (int e = 0; e < static_cast<int>(to.entries.size()); ++e)
    if (to.entries[static_cast<size_t>(e)].side == in) by_frame[to.entries[static_cast<size_t>(e)].pose_frame].push_back(e);
  PortalJoin j;
  j.entry_of_exit.assign(from.exits.size(), -1);
  std::vector<std::int32_t> count(to.entries.size() + 1, 0);
  for (int x = 0; x < static_cast<int>(from.exits.size()); ++x) {
    const Portal& px = from.exits[static_cast<size_t>(x)];
    if (px.side != side) continue;
    auto it = by_frame.find(px.pose_frame);
    if (it == by_frame.end()) continue;
    float best = kAlongTolerance + kHeadingTolerance;
    for (std::int32_t e : it->second) {
      const Portal& pe = to.entries[static_cast<size_t>(e)];
      const float da = std::fabs(along(side, px) - along(side, pe)), dh = heading_gap(px.heading, pe.heading);
      if (da <= kAlongTolerance && dh <= kHeadingTolerance && da + dh < best) {
        best = da + dh;
        j.entry_of_exit[static_cast<size_t>(x)] = e;
      }
    }
    if (j.entry_of_exit[static_cast<size_t>(x)] >= 0) {
      ++j.matches;
      ++count[static_cast<size_t>(j.entry_of_exit[static_cast<size_t>(x)]) + 1];
    }
  }
  for (size_t e = 0; e + 1 < count.size(); ++e) count[e + 1] += count[e];
  j.into_exits.resize(static_cast<size_t>(count.back()));
  std::vector<std::int32_t> fill(count.begin(), count.end() - 1);
  for (int x = 0; x < static_cast<int>(from.exits.size()); ++x) {
    const std::int32_t e = j.entry_of_exit[static_cast<size_t>(x)];
    if (e >= 0) j.into_exits[static_cast<size_t>(fill[static_cast<size_t>(e)]++)] = x;
  }
  j.into_begin = std::move(count);
  return j;
}

}  // namespace mp
