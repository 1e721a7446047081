// read_bvh_units: reading takes with their units, up axis and position rule
// guessed (io/unit_guess.h).
#include <algorithm>

#include "common/error.h"
#include "io/bvh.h"
#include "io/bvh_files.h"
#include "io/unit_guess.h"

namespace mp {
namespace {

bool same_skeleton(const Skeleton& a, const Skeleton& b) {
  if (!a.same_topology(b)) return false;
  for (int j = 0; j < a.size(); ++j) {
    if (a.joints[j].offset != b.joints[j].offset || a.joints[j].end_site != b.joints[j].end_site) return false;
  }
  return true;
}

UnitGuess given_guess(const Database& raw, const UnitOptions& o) {
  UnitGuess g;
  g.source = raw.takes.empty() ? "<database>" : raw.takes[0].source;
  g.scale = g.estimate = o.scale;
  g.unit = "given";
  g.position_mode = o.guess_position_mode ? PositionMode::Replace : o.position_mode;
  g.position_note = o.guess_position_mode ? "position channels replace OFFSET (Blender's rule; not guessed)"
                                          : "position rule given";
  return g;
}

UnitGuess guess_one(const Database& raw, const UnitOptions& o) {
  const auto rule = o.guess_position_mode ? std::nullopt : std::optional<PositionMode>(o.position_mode);
  if (o.scale <= 0.0) return guess_units(raw, rule);
  try {
    UnitGuess g = guess_units(raw, rule);  // for the up axis (and the position rule)
    g.body_height_m *= o.scale / g.scale;
    g.scale = o.scale;
    g.unit = "given";
    return g;
  } catch (const Error&) {
    return given_guess(raw, o);
  }
}

void read_all(const std::vector<std::string>& names, const UnitOptions& o, const BvhTakeRead& read,
              std::vector<UnitRead>& out) {
  for_each_bvh_file(names, BvhOptions{}, [&](size_t i, const BvhOptions& per_file) {
    out[i].db = read(i, per_file);
    out[i].guess = guess_one(out[i].db, o);
  });
}

// Files of one skeleton get the median of their scales.
void share_scales(std::vector<UnitRead>& reads) {
  std::vector<bool> done(reads.size(), false);
  for (size_t i = 0; i < reads.size(); ++i) {
    if (done[i]) continue;
    std::vector<size_t> group;
    for (size_t k = i; k < reads.size(); ++k) {
      if (!done[k] && same_skeleton(reads[i].db.skeleton, reads[k].db.skeleton)) group.push_back(k), done[k] = true;
    }
    std::vector<double> scales;
    for (size_t k : group) scales.push_back(reads[k].guess.scale);
    std::nth_element(scales.begin(), scales.begin() + static_cast<long>(scales.size() / 2), scales.end());
    const double shared = scales[scales.size() / 2];
    for (size_t k : group) {
      UnitGuess& g = reads[k].guess;
      g.body_height_m *= shared / g.scale;
      g.scale = shared;
    }
  }
}

}  // namespace

std::vector<UnitRead> read_bvh_units(const std::vector<std::string>& paths, const UnitOptions& options) {
  return read_bvh_units(paths, options,
                        [&](size_t i, const BvhOptions& per_file) { return read_bvh(paths[i], per_file); });
}

std::vector<UnitRead> read_bvh_units(const std::vector<std::string>& names, const UnitOptions& options,
                                     const BvhTakeRead& read) {
  require(!names.empty(), "no BVH files given");
  std::vector<UnitRead> reads(names.size());
  read_all(names, options, read, reads);
  share_scales(reads);
  for (UnitRead& r : reads) {
    set_position_mode(r.db, r.guess.position_mode);
    make_y_up(r.db, r.guess.up_axis, r.guess.up_sign);
    r.db.scale(r.guess.scale);
  }
  return reads;
}

}  // namespace mp
