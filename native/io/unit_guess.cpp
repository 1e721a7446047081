#include "io/unit_guess.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/error.h"

namespace mp {
namespace {

// Typical adult values (anthropometric tables give thigh + shank about 0.49
// of the stature, 0.84 m for a 1.72 m adult; the BVH pelvis joint sits a
// little above the hip joints). Adults vary about +-10 % around them, so a
// continuous estimate is that good and no better.
constexpr double kLegM = 0.84;         // thigh + shin [m]
constexpr double kPelvisM = 0.90;      // pelvis joint over the lowest foot joint, standing or walking [m]
constexpr double kWalkSpeed = 1.3;     // walking pace [m/s]
constexpr double kPelvisWeight = 0.5;  // posture moves the pelvis; bones do not
constexpr double kPelvisAgree = 0.15;  // used when within 15 % of the leg's estimate
constexpr double kSpeedWeight = 0.25;  // pace varies (0.7-1.9 m/s), so it only refines the body measures
constexpr double kSpeedAgree = 0.3;    // used when within 30 % of the leg's estimate
constexpr double kMaxDisagree = 1.6;   // larger factors between measures are not a human body
// Standard units are at least 2.2x apart, so an estimate within a factor 1.2
// of one is that unit (adult legs span about that: thigh + shin 0.7-1.0 m;
// the shared captures measure 0.79-0.98 m); anything else stays as estimated.
constexpr double kSnap = 1.2;
constexpr double kOtherUp = 0.9;       // share of the pelvis-over-feet direction an axis other than Y needs
constexpr int kMaxSamples = 400;       // frames used (evenly spread): enough for percentiles

struct StandardUnit {
  const char* name;
  double metres;
};
constexpr StandardUnit kUnits[] = {{"m", 1.0},          {"cm", 0.01},          {"mm", 0.001},
                                   {"inch", 0.0254},    {"foot", 0.3048},
                                   {"CMU ASF unit", 0.0254 / 0.45}};

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

std::vector<int> subtree_depths(const Skeleton& s) {
  std::vector<int> depth(s.joints.size(), 1);
  for (int j = s.size() - 1; j > 0; --j) depth[s.joints[j].parent] = std::max(depth[s.joints[j].parent], depth[j] + 1);
  return depth;
}

std::vector<int> subtree_sizes(const Skeleton& s) {
  std::vector<int> size(s.joints.size(), 1);
  for (int j = s.size() - 1; j > 0; --j) size[s.joints[j].parent] += size[j];
  return size;
}

// The leg's chain from its root to the leaf farthest along the bones, and
// its bone lengths (each joint's OFFSET after the root, then the End Site).
struct LegChain {
  std::vector<int> joints;
  std::vector<double> bones;
};

LegChain leg_chain(const Skeleton& s, int root) {
  const auto kids = s.children();
  LegChain best;
  double best_len = -1.0;
  std::vector<std::pair<int, LegChain>> stack{{root, LegChain{{root}, {}}}};
  while (!stack.empty()) {
    auto [j, chain] = std::move(stack.back());
    stack.pop_back();
    if (kids[j].empty()) {
      if (s.joints[j].has_end_site) chain.bones.push_back(s.joints[j].end_site.norm());
      double len = 0.0;
      for (double b : chain.bones) len += b;
      if (len > best_len) best_len = len, best = chain;
      continue;
    }
    for (int k : kids[j]) {
      LegChain next = chain;
      next.joints.push_back(k);
      next.bones.push_back(s.joints[k].offset.norm());
      stack.emplace_back(k, std::move(next));
    }
  }
  return best;
}

// Leg roots. Of the pelvis's limbs (subtrees >= 3 deep), with three or more
// the legs are the two most alike in length (left and right; the torso's
// chain runs on into an arm). With two, the torso is the bigger one and the
// other holds the legs (iClone CC_Base_Pelvis -> both thighs).
std::vector<int> leg_roots(const Skeleton& s) {
  const auto kids = s.children();
  const auto depth = subtree_depths(s), size = subtree_sizes(s);
  auto limbs_of = [&](int j) {
    std::vector<int> out;
    for (int k : kids[j]) {
      if (depth[k] >= 3) out.push_back(k);
    }
    return out;
  };
  const std::vector<int> limbs = limbs_of(s.pelvis());
  if (limbs.size() < 2) return {};
  if (limbs.size() == 2) {
    const int legs = size[limbs[0]] < size[limbs[1]] ? limbs[0] : limbs[1];
    const auto sub = limbs_of(legs);
    return sub.size() >= 2 ? sub : std::vector<int>{legs};
  }
  auto length = [&](int root) {
    double sum = 0.0;
    for (double b : leg_chain(s, root).bones) sum += b;
    return sum;
  };
  std::vector<double> len;
  for (int l : limbs) len.push_back(length(l));
  std::vector<int> best;
  double best_diff = INFINITY;
  for (size_t i = 0; i < limbs.size(); ++i) {
    for (size_t k = i + 1; k < limbs.size(); ++k) {
      const double diff = std::abs(len[i] - len[k]) / std::max({len[i], len[k], 1e-12});
      if (diff < best_diff) best_diff = diff, best = {limbs[i], limbs[k]};
    }
  }
  return best;
}

// Thigh + shin: the two longest bones of the chain (hip bones, feet and toes
// are shorter in every human skeleton).
double thigh_and_shin(const LegChain& c) {
  std::vector<double> b = c.bones;
  std::sort(b.rbegin(), b.rend());
  return b.size() >= 2 ? b[0] + b[1] : 0.0;
}

// World positions (file axes) of up to kMaxSamples frames spread over the take.
struct Samples {
  std::vector<int> frames;
  std::vector<Vec3> pos;  // frames x joints
  int joints = 0;
  const Vec3& at(size_t i, int j) const { return pos[i * static_cast<size_t>(joints) + j]; }
};

Samples sample_positions(const Database& raw, PositionMode mode) {
  Samples s;
  s.joints = raw.joint_count();
  const int n = raw.frame_count(), count = std::min(n, kMaxSamples);
  Database one;
  one.skeleton = raw.skeleton;
  one.fps = raw.fps;
  one.resize_frames(1);
  std::vector<double> world(static_cast<size_t>(s.joints) * 3);
  for (int i = 0; i < count; ++i) {
    const int f = count > 1 ? static_cast<int>(static_cast<long long>(i) * (n - 1) / (count - 1)) : 0;
    std::copy_n(raw.rotation(f, 0), s.joints * 4, one.rotation(0, 0));
    std::copy_n(raw.translation(f, 0), s.joints * 3, one.translation(0, 0));
    one.position_mode = raw.position_mode;
    set_position_mode(one, mode);
    forward_kinematics(one, 0, false, world.data(), nullptr);
    s.frames.push_back(f);
    for (int j = 0; j < s.joints; ++j) s.pos.push_back(load_vec3(&world[static_cast<size_t>(j) * 3]));
  }
  return s;
}

struct Body {
  int up_axis = 1, up_sign = 1;
  double pelvis_height = 0.0;  // over the lowest foot joint, 75th percentile over frames [file units]
  double top_height = 0.0;     // highest joint over the lowest foot joint, 75th percentile [file units]
  double floor = 0.0;          // lowest foot joint's height above the file's origin, 10th percentile [file units]
};

// Up: the axis along which the pelvis sits above the feet, on average.
Body measure_body(const Samples& s, int pelvis, const std::vector<LegChain>& legs) {
  Body b;
  Vec3 mean = Vec3::Zero();
  for (size_t i = 0; i < s.frames.size(); ++i) {
    for (const LegChain& c : legs) mean += (s.at(i, pelvis) - s.at(i, c.joints.back())) / static_cast<double>(legs.size());
  }
  mean.cwiseAbs().maxCoeff(&b.up_axis);
  // BVH is Y-up by convention: another axis only on clear evidence (an
  // upright body gives ~0.99; a take lying down part of the time less).
  if (b.up_axis != 1 && std::abs(mean[b.up_axis]) < kOtherUp * mean.norm()) b.up_axis = 1;
  b.up_sign = mean[b.up_axis] < 0.0 ? -1 : 1;
  std::vector<double> pelvis_h, top_h, floors;
  for (size_t i = 0; i < s.frames.size(); ++i) {
    auto up = [&](int j) { return b.up_sign * s.at(i, j)[b.up_axis]; };
    double floor = INFINITY, top = -INFINITY;
    for (const LegChain& c : legs) {
      for (int j : c.joints) floor = std::min(floor, up(j));
    }
    for (int j = 0; j < s.joints; ++j) top = std::max(top, up(j));
    pelvis_h.push_back(up(pelvis) - floor);
    top_h.push_back(top - floor);
    floors.push_back(floor);
  }
  b.floor = percentile(floors, 0.1);  // climbing takes spend a while off the floor
  b.pelvis_height = percentile(pelvis_h, 0.75);
  b.top_height = percentile(top_h, 0.75);
  return b;
}

// Median ground speed of the pelvis while it moves (faster than half a leg
// length per second), in file units per second; 0 with under 1 s of moving.
double walking_speed(const Database& raw, const Samples& s, const Body& b, int pelvis, double leg) {
  std::vector<double> speeds;
  double moving_seconds = 0.0;
  for (size_t i = 1; i < s.frames.size(); ++i) {
    if (raw.take_of(s.frames[i]) != raw.take_of(s.frames[i - 1])) continue;
    const double dt = (s.frames[i] - s.frames[i - 1]) / raw.fps;
    Vec3 d = s.at(i, pelvis) - s.at(i - 1, pelvis);
    d[b.up_axis] = 0.0;
    const double v = d.norm() / dt;
    if (v > 0.5 * leg) speeds.push_back(v), moving_seconds += dt;
  }
  return moving_seconds >= 1.0 ? percentile(speeds, 0.5) : 0.0;
}

// How far a body is from a human standing on the file's ground plane: the
// pelvis-over-feet ratio against the human one (log), plus the feet's
// distance from height 0 in leg lengths.
double misfit(const Body& b, double leg) {
  const double ratio = std::max(b.pelvis_height, 1e-12) / leg / (kPelvisM / kLegM);
  return std::abs(std::log(ratio)) + std::abs(b.floor) / leg;
}

bool plausible(const Body& b, double leg) {
  const double ratio = b.pelvis_height / leg / (kPelvisM / kLegM);
  return ratio < kMaxDisagree && ratio > 1.0 / kMaxDisagree && std::abs(b.floor) < 0.5 * leg;
}

bool add_differs(const Skeleton& s) {
  for (const Joint& j : s.joints) {
    for (Channel c : j.channels) {
      if (is_position(c) && j.offset[channel_axis(c)] != 0.0) return true;
    }
  }
  return false;
}

// Replace (Blender's rule) unless it gives an implausible body (the pelvis
// too far from the feet for the leg length, or the feet far off the ground
// plane) and adding OFFSET fits a human better (iClone CC: root OFFSET 105,
// Yposition 7 puts the feet about 1 m under the floor).
PositionMode choose_position_mode(const Database& raw, int pelvis, const std::vector<LegChain>& legs, double leg,
                                  std::string& note) {
  note = "position channels replace OFFSET (Blender's rule)";
  if (!add_differs(raw.skeleton)) return PositionMode::Replace;
  const Body replace = measure_body(sample_positions(raw, PositionMode::Replace), pelvis, legs);
  const Body add = measure_body(sample_positions(raw, PositionMode::Add), pelvis, legs);
  auto state = [&](const Body& b) {
    return "pelvis " + num(b.pelvis_height / leg) + " leg lengths over the feet, feet at " + num(b.floor / leg) +
           " leg lengths from the ground plane";
  };
  if (plausible(replace, leg) || misfit(add, leg) >= misfit(replace, leg)) {
    note += " (replacing: " + state(replace) + "; adding: " + state(add) + ")";
    return PositionMode::Replace;
  }
  note = "position channels added to OFFSET: replacing puts the " + state(replace) + "; adding the " + state(add);
  return PositionMode::Add;
}

UnitMeasure make_measure(const std::string& name, double value, double reference, double weight,
                         const std::string& note) {
  return {name, value, reference, value > 0.0 ? reference / value : 0.0, weight, note};
}

std::string implausible(const std::string& source, const std::string& why) {
  return source + ": implausible proportions for a human skeleton (" + why +
         "), so its units cannot be guessed; pass the metres per file unit explicitly (--scale)";
}

double combine(const std::vector<UnitMeasure>& m) {
  double sum = 0.0, weights = 0.0;
  for (const UnitMeasure& x : m) {
    if (x.weight > 0.0) sum += x.weight * std::log(x.metres_per_unit), weights += x.weight;
  }
  return std::exp(sum / weights);
}

void snap(UnitGuess& g) {
  g.scale = g.estimate;
  double best = std::log(kSnap);
  for (const StandardUnit& u : kUnits) {
    const double err = std::abs(std::log(g.estimate / u.metres));
    if (err < best) best = err, g.scale = u.metres, g.unit = u.name;
  }
}

std::vector<LegChain> find_legs(const Skeleton& s, const std::string& source) {
  std::vector<LegChain> legs;
  for (int r : leg_roots(s)) {
    LegChain c = leg_chain(s, r);
    if (thigh_and_shin(c) > 0.0) legs.push_back(std::move(c));
  }
  require(!legs.empty(), source + ": no legs found below the pelvis joint '" + s.joints[s.pelvis()].name +
                             "' (not a human skeleton?), so its units cannot be guessed; pass the metres per "
                             "file unit explicitly (--scale)");
  return legs;
}

// Pelvis height and walking speed as measures; throws on implausible bodies.
void add_motion_measures(UnitGuess& g, const Database& raw, const Samples& s, const Body& body, int pelvis,
                         double leg) {
  const double ratio = body.pelvis_height / leg / (kPelvisM / kLegM);
  if (ratio > kMaxDisagree) {
    fail(implausible(g.source, "the pelvis sits " + num(body.pelvis_height) + " units over the feet, " +
                                   num(body.pelvis_height / leg) + " leg lengths; a human stands at about " +
                                   num(kPelvisM / kLegM)));
  }
  // The leg length is the anchor (bones do not depend on the pose); the
  // others refine it only when they agree with it within human variation.
  const bool agrees = std::abs(std::log(ratio)) < std::log(1.0 + kPelvisAgree);
  g.measures.push_back(make_measure("pelvis height", body.pelvis_height, kPelvisM, agrees ? kPelvisWeight : 0.0,
                                    agrees ? "pelvis over the lowest foot joint, 75th percentile of the frames"
                                           : "disagrees with the leg length (crouching, sitting, dancing or "
                                             "jumping take?): not used"));
  const double speed = walking_speed(raw, s, body, pelvis, leg);
  if (speed <= 0.0) return;
  const double leg_scale = kLegM / leg;
  const bool walking = std::abs(std::log(kWalkSpeed / speed / leg_scale)) < std::log(1.0 + kSpeedAgree);
  g.measures.push_back(make_measure("walking speed", speed, kWalkSpeed, walking ? kSpeedWeight : 0.0,
                                    walking ? "median pelvis ground speed while moving [units/s]"
                                            : "not walking pace for the leg length (running, dancing, turning "
                                              "on the spot?): not used"));
}

}  // namespace

void set_position_mode(Database& db, PositionMode mode) {
  if (db.position_mode == mode) return;
  const double sign = mode == PositionMode::Add ? 1.0 : -1.0;
  for (int j = 0; j < db.joint_count(); ++j) {
    const Joint& joint = db.skeleton.joints[j];
    for (Channel c : joint.channels) {
      if (!is_position(c)) continue;
      const int a = channel_axis(c);
      for (int f = 0; f < db.frame_count(); ++f) db.translation(f, j)[a] += sign * joint.offset[a];
    }
  }
  db.position_mode = mode;
}

void make_y_up(Database& db, int up_axis, int up_sign) {
  require(up_axis >= 0 && up_axis <= 2 && (up_sign == 1 || up_sign == -1), "make_y_up: bad up axis");
  if (up_axis == 1 && up_sign == 1) return;
  Vec3 up = Vec3::Zero();
  up[up_axis] = up_sign;
  const Quat r = Quat::FromTwoVectors(up, Vec3::UnitY());
  Joint& root = db.skeleton.joints[0];
  root.offset = r * root.offset;
  for (int f = 0; f < db.frame_count(); ++f) {
    store_vec3(r * load_vec3(db.translation(f, 0)), db.translation(f, 0));
    store_quat((r * load_quat(db.rotation(f, 0))).normalized(), db.rotation(f, 0));
  }
}

UnitGuess guess_units(const Database& raw, std::optional<PositionMode> rule) {
  UnitGuess g;
  g.source = raw.takes.empty() ? "<database>" : raw.takes[0].source;
  require(raw.position_mode == PositionMode::Replace, g.source + ": guess_units needs the take read with replace");
  require(raw.frame_count() > 0, g.source + ": no frames to guess units from");
  const Skeleton& s = raw.skeleton;
  const std::vector<LegChain> legs = find_legs(s, g.source);
  double leg = 0.0;
  for (const LegChain& c : legs) leg += thigh_and_shin(c) / static_cast<double>(legs.size());
  const int pelvis = s.pelvis();
  if (rule) {
    g.position_mode = *rule;
    g.position_note = *rule == PositionMode::Add ? "position channels added to OFFSET (given)"
                                                 : "position channels replace OFFSET (given)";
  } else {
    g.position_mode = choose_position_mode(raw, pelvis, legs, leg, g.position_note);
  }
  const Samples samples = sample_positions(raw, g.position_mode);
  const Body body = measure_body(samples, pelvis, legs);
  g.up_axis = body.up_axis;
  g.up_sign = body.up_sign;
  g.measures.push_back(make_measure("leg length", leg, kLegM, 1.0, "thigh + shin from the OFFSETs, mean of " +
                                                                       std::to_string(legs.size()) + " legs"));
  add_motion_measures(g, raw, samples, body, pelvis, leg);
  g.estimate = combine(g.measures);
  snap(g);
  g.body_height_m = body.top_height * g.scale;
  if (g.body_height_m < 0.3 || g.body_height_m > 4.0) {
    fail(implausible(g.source, "at " + num(g.scale) + " m per unit the body would be " + num(g.body_height_m) +
                                   " m tall"));
  }
  return g;
}

std::string UnitGuess::describe() const {
  static const char* axes = "XYZ";
  std::string out = num(scale) + " m per unit" + (unit.empty() ? " (estimated)" : " (" + unit + ")") + " from";
  for (const UnitMeasure& m : measures) {
    out += " " + m.name + " " + num(m.file_units) + " -> " + num(m.metres_per_unit) + (m.weight > 0.0 ? "" : " (not used)") + ";";
  }
  out += std::string(" ") + (up_sign > 0 ? "+" : "-") + axes[up_axis] + " up; " + position_note;
  return out;
}

}  // namespace mp
