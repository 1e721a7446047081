// Unit tests of the motion room: quaternion/Euler conversions, forward
// kinematics on a hand-made skeleton, resampling.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "check.h"
#include "motion/database.h"
#include "motion/frame_distance.h"
#include "motion/frame_distance_bound.h"
#include "motion/quat.h"
#include "motion/quatf_sse.h"
#include "motion/two_bone_ik_lanes.h"

using namespace mp;

namespace {

const int kOrders[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};

// Rotation matrix of R_i(a) R_j(b) R_k(c) built from explicit matrices, an
// oracle independent of the quaternion code under test.
Eigen::Matrix3d axis_matrix(int axis, double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  m(u, u) = c;
  m(u, v) = -s;
  m(v, u) = s;
  m(v, v) = c;
  return m;
}

double quat_distance(const Quat& a, const Quat& b) { return rotation_angle_between(a, b); }

// A two-joint chain: root (6 channels) -> child (offset 0,1,0) -> End Site.
Database two_joint_db(int frames, double fps) {
  Database db;
  Joint root;
  root.name = "root";
  root.channels = {Channel::Xposition, Channel::Yposition, Channel::Zposition, Channel::Zrotation,
                   Channel::Xrotation, Channel::Yrotation};
  Joint child;
  child.name = "child";
  child.parent = 0;
  child.offset = Vec3(0, 1, 0);
  child.channels = {Channel::Zrotation, Channel::Xrotation, Channel::Yrotation};
  child.has_end_site = true;
  child.end_site = Vec3(0, 0.5, 0);
  db.skeleton.joints = {root, child};
  db.fps = fps;
  db.resize_frames(frames);
  db.takes.push_back({"synthetic", 0, frames});
  for (int f = 0; f < frames; ++f) {
    store_vec3(Vec3(f * 0.1, 1.0, -f * 0.2), db.translation(f, 0));
    store_vec3(Vec3(0, 1, 0), db.translation(f, 1));
    store_quat(axis_rotation(1, 0.05 * f), db.rotation(f, 0));
    store_quat(axis_rotation(0, 0.3 * std::sin(0.2 * f)) * axis_rotation(2, 0.01 * f), db.rotation(f, 1));
  }
  return db;
}

// A gait-like cycle: joints swinging about fixed axes (one spinning all the
// way round, so its rotations roam beyond 90 degrees of any mean), signs
// flipped at random (the same rotations), noisy rates.
struct CycleTables {
  int frames = 0, joints = 0;
  std::vector<float> rot, rate;
  std::vector<double> weights;
};

CycleTables cycle_tables(int frames, int joints, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  CycleTables t;
  t.frames = frames;
  t.joints = joints;
  for (int k = 0; k < joints; ++k) t.weights.push_back(1.0 / (1 + k));
  for (int f = 0; f < frames; ++f) {
    const double phase = 2 * 3.14159265358979 * f / 60.0 + 0.01 * noise(rng);
    for (int k = 0; k < joints; ++k) {
      Eigen::Vector3d axis(std::sin(k + 1.0), std::cos(2.0 * k), 0.5);
      axis.normalize();
      const double angle = k == joints - 1 ? std::fmod(phase, 2 * 3.14159265358979) : 0.6 * std::sin(phase + k);
      const double sign = rng() % 2 ? 1.0 : -1.0;
      const double c = std::cos(angle / 2) * sign, sn = std::sin(angle / 2) * sign;
      for (double v : {c, sn * axis.x(), sn * axis.y(), sn * axis.z()}) t.rot.push_back(static_cast<float>(v));
      for (int c3 = 0; c3 < 3; ++c3) t.rate.push_back(static_cast<float>(3 * std::cos(phase + k + c3) + 0.2 * noise(rng)));
    }
  }
  return t;
}

double joint_terms(const CycleTables& t, const float* qa, const float* ua, int b, double nu) {
  double sum = 0;
  for (int k = 0; k < t.joints; ++k)
    sum += frame_distance_term(qa + 4 * k, &t.rot[(static_cast<size_t>(b) * t.joints + k) * 4], ua + 3 * k,
                               &t.rate[(static_cast<size_t>(b) * t.joints + k) * 3], t.weights[static_cast<size_t>(k)],
                               nu * nu);
  return sum;
}

}  // namespace

TEST(frame_distance_bound_never_exceeds_the_joint_terms_and_is_tight_on_a_cycle) {
  const CycleTables t = cycle_tables(600, 8, 11);
  const double nu = 0.1;
  const FrameDistanceBound bound(t.rot, t.rate, t.joints, t.weights, nu);
  std::vector<double> ratio;
  std::mt19937 rng(5);
  std::vector<float> other_rate(static_cast<size_t>(t.joints) * 3);
  for (int a = 0; a < t.frames; a += 7) {
    const float* qa = &t.rot[static_cast<size_t>(a) * t.joints * 4];
    // Once with the table's rates, once with other ones (a query whose next played frame is not a + 1).
    for (int pass = 0; pass < 2; ++pass) {
      const float* ua = &t.rate[static_cast<size_t>(a) * t.joints * 3];
      if (pass == 1) {
        for (float& v : other_rate) v = static_cast<float>(static_cast<int>(rng() % 2001) - 1000) / 200.0f;
        ua = other_rate.data();
      }
      const FrameDistanceBound::Projected pa = bound.project(qa, ua);
      for (int b = 0; b < t.frames; ++b) {
        const double exact = joint_terms(t, qa, ua, b, nu), lb = bound.lower_bound2(pa, b);
        if (!(lb <= exact)) {
          CHECK(lb <= exact);
          return;
        }
        if (pass == 0 && exact > 1e-3) ratio.push_back(lb / exact);
      }
    }
  }
  // Useful, not only valid: the cycle is one-dimensional, so 16 axes hold nearly all of it.
  std::sort(ratio.begin(), ratio.end());
  CHECK(!ratio.empty() && ratio[ratio.size() / 2] > 0.8);
}

TEST(frame_distance_bound_is_zero_or_nan_where_it_cannot_say_more) {
  CycleTables t = cycle_tables(50, 3, 2);
  for (int c = 0; c < 4; ++c) t.rot[4 * 4 + c] = 0.0f;  // frame 1's joint 1: no rotation at all (no chord bound)
  const FrameDistanceBound bound(t.rot, t.rate, t.joints, t.weights, 0.1);
  const FrameDistanceBound::Projected p0 = bound.project(&t.rot[0], &t.rate[0]);
  CHECK(bound.lower_bound2(p0, 0) == 0.0);
  for (int b = 0; b < t.frames; ++b) CHECK(bound.lower_bound2(p0, b) <= joint_terms(t, &t.rot[0], &t.rate[0], b, 0.1));
  std::vector<float> nan_rate(t.rate.begin(), t.rate.begin() + 9);
  nan_rate[0] = std::nanf("");
  const FrameDistanceBound::Projected pn = bound.project(&t.rot[0], nan_rate.data());
  CHECK(!(bound.lower_bound2(pn, 3) >= 0.0));  // NaN: no comparison drops a sample
}


TEST(quat_storage_is_wxyz) {
  const Quat q(0.5, 0.1, 0.2, 0.3);  // Eigen's constructor takes w first...
  double s[4];
  store_quat(q, s);
  CHECK(s[0] == 0.5 && s[1] == 0.1 && s[2] == 0.2 && s[3] == 0.3);
  CHECK(q.coeffs()[3] == 0.5);  // ...but coeffs() is x, y, z, w: the pitfall
  const Quat r = load_quat(s);
  CHECK(r.w() == 0.5 && r.x() == 0.1 && r.z() == 0.3);
}

TEST(euler_matches_matrix_oracle_all_orders) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0), mid(-1.5, 1.5);
  for (const auto& order : kOrders) {
    for (int n = 0; n < 200; ++n) {
      const double a[3] = {u(rng), mid(rng), u(rng)};
      const Quat q = quat_from_euler(order, a);
      const Eigen::Matrix3d m = axis_matrix(order[0], a[0]) * axis_matrix(order[1], a[1]) * axis_matrix(order[2], a[2]);
      CHECK((q.toRotationMatrix() - m).norm() < 1e-12);
    }
  }
}

TEST(euler_round_trip_all_orders) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-M_PI, M_PI), mid(-1.55, 1.55);
  for (const auto& order : kOrders) {
    double worst = 0.0, worst_angle = 0.0;
    for (int n = 0; n < 500; ++n) {
      const double a[3] = {u(rng), mid(rng), u(rng)};
      const Quat q = quat_from_euler(order, a);
      double b[3];
      euler_from_quat(q, order, b);
      worst = std::max(worst, quat_distance(q, quat_from_euler(order, b)));
      // Away from gimbal lock the angles themselves come back (mod 2 pi).
      for (int i = 0; i < 3; ++i) worst_angle = std::max(worst_angle, std::abs(std::remainder(a[i] - b[i], 2 * M_PI)));
    }
    CHECK(worst < 1e-9);
    CHECK(worst_angle < 1e-7);
  }
}

TEST(euler_round_trip_near_and_at_gimbal_lock) {
  const double middles[] = {M_PI / 2, -M_PI / 2, M_PI / 2 - 1e-7, -M_PI / 2 + 1e-9, M_PI / 2 - 1e-4, M_PI / 2 + 1e-6};
  for (const auto& order : kOrders) {
    for (double b1 : middles) {
      for (double a0 : {0.0, 0.7, -2.9}) {
        for (double a2 : {0.0, 1.3, -0.4}) {
          const double a[3] = {a0, b1, a2};
          const Quat q = quat_from_euler(order, a);
          double b[3];
          euler_from_quat(q, order, b);
          for (int i = 0; i < 3; ++i) CHECK(std::isfinite(b[i]));
          // The angles are not unique here, the rotation must be.
          CHECK(quat_distance(q, quat_from_euler(order, b)) < 1e-6);
        }
      }
    }
  }
}

TEST(y_up_to_z_up_maps_x_y_z_to_x_minus_z_y) {
  const Vec3 v = y_up_to_z_up() * Vec3(1, 2, 3);
  CHECK_NEAR(v.x(), 1, 1e-15);
  CHECK_NEAR(v.y(), -3, 1e-15);
  CHECK_NEAR(v.z(), 2, 1e-15);
}

TEST(slerp_shortest_takes_short_arc) {
  const Quat a = axis_rotation(2, 0.0);
  Quat b = axis_rotation(2, 1.0);
  b.coeffs() *= -1.0;  // same rotation, opposite hemisphere
  const Quat m = slerp_shortest(a, b, 0.5);
  CHECK(quat_distance(m, axis_rotation(2, 0.5)) < 1e-12);
  CHECK_NEAR(rotation_angle_between(a, b), 1.0, 1e-12);
}

TEST(fk_hand_made_chain) {
  Database db = two_joint_db(1, 30);
  store_vec3(Vec3(1, 2, 3), db.translation(0, 0));
  store_quat(axis_rotation(2, M_PI / 2), db.rotation(0, 0));  // root 90 deg about Z
  store_quat(axis_rotation(0, M_PI / 2), db.rotation(0, 1));  // child 90 deg about X
  double pos[6], rot[8];
  forward_kinematics(db, 0, false, pos, rot);
  // child = root + Rz(90) (0, 1, 0) = (1, 2, 3) + (-1, 0, 0)
  CHECK_NEAR(pos[0], 1, 1e-12);
  CHECK_NEAR(pos[1], 2, 1e-12);
  CHECK_NEAR(pos[2], 3, 1e-12);
  CHECK_NEAR(pos[3], 0, 1e-12);
  CHECK_NEAR(pos[4], 2, 1e-12);
  CHECK_NEAR(pos[5], 3, 1e-12);
  const Quat child_world = load_quat(rot + 4);
  CHECK(quat_distance(child_world, axis_rotation(2, M_PI / 2) * axis_rotation(0, M_PI / 2)) < 1e-12);
  // Blender axes: (x, y, z) -> (x, -z, y).
  forward_kinematics(db, 0, true, pos, rot);
  CHECK_NEAR(pos[3], 0, 1e-12);
  CHECK_NEAR(pos[4], -3, 1e-12);
  CHECK_NEAR(pos[5], 2, 1e-12);
  CHECK(quat_distance(load_quat(rot), y_up_to_z_up() * axis_rotation(2, M_PI / 2)) < 1e-12);
}

TEST(fk_all_equals_per_frame_fk) {
  const Database db = two_joint_db(1000, 120);  // enough frames for several threads
  std::vector<double> all(static_cast<size_t>(db.frame_count()) * 2 * 3), rot(static_cast<size_t>(db.frame_count()) * 2 * 4);
  forward_kinematics_all(db, true, all.data(), rot.data());
  for (int f = 0; f < db.frame_count(); f += 37) {
    double p[6], r[8];
    forward_kinematics(db, f, true, p, r);
    for (int i = 0; i < 6; ++i) CHECK(p[i] == all[static_cast<size_t>(f) * 6 + i]);
    for (int i = 0; i < 8; ++i) CHECK(r[i] == rot[static_cast<size_t>(f) * 8 + i]);
  }
}

TEST(resample_integer_ratio_picks_frames_exactly) {
  const Database db = two_joint_db(9, 120);
  const Database out = resample(db, 30);
  CHECK(out.frame_count() == 3);
  CHECK(out.fps == 30);
  CHECK(out.takes.size() == 1 && out.takes[0].frame_count == 3);
  for (int k = 0; k < 3; ++k) {
    for (int j = 0; j < 2; ++j) {
      for (int i = 0; i < 4; ++i) CHECK(out.rotation(k, j)[i] == db.rotation(4 * k, j)[i]);
      for (int i = 0; i < 3; ++i) CHECK(out.translation(k, j)[i] == db.translation(4 * k, j)[i]);
    }
  }
  // 4k+1 source frames keep the last one; 4k+3 drop the tail.
  CHECK(resample(two_joint_db(11, 120), 30).frame_count() == 3);
}

TEST(resample_snaps_rates_written_with_few_digits) {
  // 0.0083333 s is how BVH files write 1/120 s: 120.0005 fps.
  const Database db = two_joint_db(13, 1.0 / 0.0083333);
  const Database out = resample(db, 30);
  CHECK(out.frame_count() == 4);
  for (int k = 0; k < 4; ++k) CHECK(out.rotation(k, 1)[1] == db.rotation(4 * k, 1)[1]);
  const Database same = resample(db, 120);
  CHECK(same.rotations == db.rotations);
  const Database up = resample(two_joint_db(4, 1.0 / 0.033333), 60);  // 30 -> 60
  CHECK(up.frame_count() == 7);
  CHECK(up.rotation(2, 1)[1] == two_joint_db(4, 1.0 / 0.033333).rotation(1, 1)[1]);
  CHECK(same_frame_rate(1.0 / 0.008333, 1.0 / 0.0083333));
  CHECK(!same_frame_rate(120, 119.9));
}

TEST(resample_same_rate_is_exact_copy) {
  const Database db = two_joint_db(25, 60);
  const Database out = resample(db, 60);
  CHECK(out.frame_count() == 25);
  CHECK(out.rotations == db.rotations);
  CHECK(out.translations == db.translations);
}

TEST(resample_non_integer_ratio_slerps) {
  const Database db = two_joint_db(30, 120);
  const Database out = resample(db, 50);  // 2.4 source frames per output frame
  CHECK(out.frame_count() == static_cast<int>(std::floor(29 / 2.4)) + 1);
  for (int k = 0; k < out.frame_count(); ++k) {
    const double s = k * 2.4;
    const int i0 = static_cast<int>(std::floor(s + 1e-9));
    const double t = s - i0;
    for (int j = 0; j < 2; ++j) {
      // Independent slerp: q0 (q0^-1 q1)^t via axis-angle.
      const Quat q0 = load_quat(db.rotation(i0, j));
      const Quat q1 = load_quat(db.rotation(std::min(i0 + 1, 29), j));
      Quat d = q0.conjugate() * q1;
      if (d.w() < 0) d.coeffs() *= -1.0;
      const Eigen::AngleAxisd aa(d);
      const Quat expect = q0 * Quat(Eigen::AngleAxisd(aa.angle() * t, aa.axis()));
      CHECK(quat_distance(load_quat(out.rotation(k, j)), expect) < 1e-9);
      for (int i = 0; i < 3; ++i) {
        const double a = db.translation(i0, j)[i], b = db.translation(std::min(i0 + 1, 29), j)[i];
        CHECK_NEAR(out.translation(k, j)[i], a + t * (b - a), 1e-12);
      }
    }
  }
}

TEST(resample_keeps_takes_separate) {
  Database db = two_joint_db(9, 120);
  db.append(two_joint_db(5, 120));
  CHECK(db.takes.size() == 2 && db.takes[1].first_frame == 9);
  const Database out = resample(db, 30);
  CHECK(out.takes.size() == 2);
  CHECK(out.takes[0].frame_count == 3 && out.takes[1].frame_count == 2 && out.takes[1].first_frame == 3);
  // Second take's first output frame is the second take's first source frame.
  for (int i = 0; i < 3; ++i) CHECK(out.translation(3, 0)[i] == db.translation(9, 0)[i]);
  CHECK_THROWS(resample(db, 0.0), "positive");
}

TEST(append_rejects_other_skeleton_or_rate) {
  Database a = two_joint_db(3, 30);
  Database b = two_joint_db(3, 60);
  CHECK_THROWS(a.append(b), "frame rate");
  Database c = two_joint_db(3, 30);
  c.skeleton.joints[1].name = "other";
  CHECK_THROWS(a.append(c), "skeleton differs");
  CHECK(a.frame_count() == 3);  // nothing changed
}

TEST(scale_and_validate) {
  Database db = two_joint_db(4, 30);
  db.scale(0.01);
  CHECK_NEAR(db.skeleton.joints[1].offset.y(), 0.01, 1e-15);
  CHECK_NEAR(db.translation(3, 0)[2], -0.006, 1e-15);
  db.validate();
  CHECK_THROWS(db.scale(-1.0), "positive");
  db.rotation(2, 1)[0] = NAN;
  CHECK_THROWS(db.validate(), "non-finite");
}

TEST(skeleton_pelvis_and_height) {
  Skeleton s;
  Joint root;
  root.name = "root";
  s.joints.push_back(root);
  Joint hips;
  hips.name = "hips";
  hips.parent = 0;
  hips.offset = Vec3(0, 90, 0);
  s.joints.push_back(hips);
  for (const char* n : {"spine", "leg_l", "leg_r"}) {
    Joint j;
    j.name = n;
    j.parent = 1;
    j.offset = std::string(n) == "spine" ? Vec3(0, 10, 0) : Vec3(0, -85, 0);
    j.has_end_site = true;
    j.end_site = std::string(n) == "spine" ? Vec3(0, 70, 0) : Vec3(0, -5, 0);
    s.joints.push_back(j);
  }
  s.validate();
  CHECK(s.pelvis() == 0);  // three children, but too shallow to be limbs: fall back to 0
  // With three-joint legs and spine the hips are the pelvis.
  Skeleton deep = s;
  for (int leg : {3, 4}) {
    for (const char* part : {"calf", "foot"}) {
      Joint j;
      j.name = deep.joints[leg].name + part;
      j.parent = part[0] == 'c' ? leg : deep.size() - 1;
      deep.joints.push_back(j);
    }
  }
  Joint chest;
  chest.name = "chest";
  chest.parent = 2;
  deep.joints.push_back(chest);
  Joint neck = chest;
  neck.name = "neck";
  neck.parent = deep.size() - 1;
  deep.joints.push_back(neck);
  deep.validate();
  CHECK(deep.pelvis() == 1);
  // A knee with three shallow children (twist and share bones, iClone CC)
  // under a hip that splits into pelvis + waist: the hip is the pelvis.
  Skeleton cc;
  const char* names[] = {"hip", "pelvis", "thigh_l", "calf_l", "foot_l", "twist", "share", "toe", "thigh_r", "calf_r",
                         "foot_r", "waist", "spine1", "spine2"};
  const int parents[] = {-1, 0, 1, 2, 3, 3, 3, 4, 1, 8, 9, 0, 11, 12};
  for (int i = 0; i < 14; ++i) {
    Joint j;
    j.name = names[i];
    j.parent = parents[i];
    cc.joints.push_back(j);
  }
  cc.validate();
  CHECK(cc.pelvis() == 0);
  CHECK_NEAR(s.rest_height(1), 170, 1e-12);  // from 0 (feet tips) to 170 (head tip)
  s.joints.push_back(s.joints[2]);
  CHECK_THROWS(s.validate(), "duplicate joint name");
}

// quatf_sse.h's lanes must give quatf.h's results bit for bit (the foot
// lock's output is claimed unchanged by them): random rotations, vectors of
// all sizes, signed zeros, unnormalised quaternions.
TEST(quatf_lanes_match_the_plain_forms_bit_for_bit) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  auto same = [](const void* a, const void* b, size_t n) { return std::memcmp(a, b, n) == 0; };
  for (int i = 0; i < 20000; ++i) {
    const float s = i % 3 == 0 ? 1e-3f : i % 3 == 1 ? 1.0f : 40.0f;
    rt::Q4 a{u(rng), u(rng), u(rng), u(rng)}, b{u(rng), u(rng), u(rng), u(rng)};
    rt::V3 v{s * u(rng), s * u(rng), s * u(rng)};
    if (i % 50 == 0) a = {0.0f, -0.0f, 0.0f, 1.0f}, v = {-0.0f, 0.0f, 0.0f};
    const rt::Q4 m = rt::to_q4(rt::mul(rt::lanes(a), rt::load_lanes(&b.w))), m0 = rt::mul(a, b);
    const rt::V3 r = rt::to_v3(rt::rotate(rt::lanes(a), rt::lanes(v))), r0 = rt::rotate(a, v);
    const rt::Q4 c = rt::to_q4(rt::conj(rt::lanes(a))), c0 = rt::conj(a);
    const rt::Q4 n = rt::to_q4(rt::normalized(rt::lanes(b))), n0 = rt::normalized(b);
    CHECK(same(&m, &m0, sizeof m));
    CHECK(same(&r, &r0, sizeof r));
    CHECK(same(&c, &c0, sizeof c));
    CHECK(same(&n, &n0, sizeof n));
    rt::V3 stored;
    rt::store_v3(rt::rotate(rt::lanes(a), rt::lanes(v)), &stored);
    CHECK(same(&stored, &r0, sizeof stored));
    float near[4] = {b.w, b.x, b.y, b.z}, near0[4] = {b.w, b.x, b.y, b.z};
    rt::store_near(rt::lanes(a), near);
    const float side = a.w * near0[0] + a.x * near0[1] + a.y * near0[2] + a.z * near0[3];
    rt::store_q(side < 0 ? rt::Q4{-a.w, -a.x, -a.y, -a.z} : a, near0);
    CHECK(same(near, near0, sizeof near));
  }
}

#ifdef MP_QUATF_SSE
// quatf_sse.h's four-quaternion columns (pose synthesis' offsets) must give
// quatf.h's mul, normalized and hemisphere test bit for bit, lane by lane.
TEST(quatf_columns_match_the_plain_forms_bit_for_bit) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  for (int i = 0; i < 5000; ++i) {
    alignas(16) float a[4][4], b[4][4], got[4][4], want[4][4];
    for (int l = 0; l < 4; ++l)
      for (int c = 0; c < 4; ++c) {
        a[l][c] = (i % 7 == 0 && c == 0) ? -0.0f : u(rng);
        b[l][c] = u(rng) * (i % 3 == 0 ? 1e-3f : 1.0f);
      }
    const rt::Quats4 qa = rt::load_quats4(a[0], a[1], a[2], a[3]), qb = rt::load_quats4(b[0], b[1], b[2], b[3]);
    rt::store_quats4(rt::in_hemisphere(rt::normalized(rt::mul(qa, qb)), qb), got[0], got[1], got[2], got[3]);
    for (int l = 0; l < 4; ++l) {
      rt::Q4 q = rt::normalized(rt::mul(rt::load_q(a[l]), rt::load_q(b[l])));
      const float* p = b[l];
      if (q.w * p[0] + q.x * p[1] + q.y * p[2] + q.z * p[3] < 0) q = {-q.w, -q.x, -q.y, -q.z};
      rt::store_q(q, want[l]);
    }
    CHECK(std::memcmp(got, want, sizeof got) == 0);
  }
}
#endif

#ifdef MP_QUATF_SSE
// A leg for the IK tests (case i of a sequence): all sizes and bends, goals
// near and out of reach, hinges along the knee's own axis or tilted far off it.
namespace {

struct IkCase {
  Eigen::Vector3f hip, knee, ankle, goal, axis;
};

IkCase random_ik_case(std::mt19937& rng, int i) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  using V = Eigen::Vector3f;
  const float scale = i % 3 == 0 ? 0.01f : i % 3 == 1 ? 1.0f : 40.0f;
  const V hip = scale * V(u(rng), u(rng), 1 + u(rng));
  const V knee = hip + scale * V(0.1f * u(rng), 0.1f * u(rng), -0.45f + 0.05f * u(rng));
  const V ankle = knee + scale * V(0.3f * u(rng), 0.3f * u(rng), -0.4f + 0.05f * u(rng));
  const V goal = ankle + scale * (i % 4 == 0 ? 1.0f : 0.1f) * V(u(rng), u(rng), u(rng));
  V axis = (hip - knee).cross(ankle - knee);
  if (axis.norm() < 1e-12f) axis = V::UnitX();
  axis = (axis.normalized() + (i % 5 == 0 ? 2.0f : 0.1f) * V(u(rng), u(rng), u(rng))).normalized();
  return {hip, knee, ankle, goal, axis};
}

}  // namespace

// The foot lock's four-lane hinge IK must give hinge_two_bone_ik_t<float>
// bit for bit (the lock's output is claimed unchanged by it): legs of all
// sizes and bends, goals near and out of reach, hinges along the knee's own
// axis or tilted far off it (where both must refuse: the fallback's case).
TEST(hinge_ik_lanes_match_the_eigen_form_bit_for_bit) {
  std::mt19937 rng(23);
  using V = Eigen::Vector3f;
  int solved = 0, refused = 0;
  for (int i = 0; i < 20000; ++i) {
    const IkCase leg = random_ik_case(rng, i);
    const V &hip = leg.hip, &knee = leg.knee, &ankle = leg.ankle, &goal = leg.goal, &axis = leg.axis;
    Eigen::Quaternionf du, dk;
    const bool want = hinge_two_bone_ik_t<float>(hip, knee, ankle, goal, axis, &du, &dk);
    auto lanes = [](const V& v) { return rt::lanes(rt::V3{v.x(), v.y(), v.z()}); };
    rt::Lanes swing, bend;
    const bool got = rt::hinge_two_bone_ik_lanes(lanes(hip), lanes(knee), lanes(ankle), lanes(goal), lanes(axis),
                                                 &swing, &bend);
    CHECK(got == want);
    if (!got || !want) {
      ++refused;
      continue;
    }
    ++solved;
    const rt::Q4 s = rt::to_q4(swing), b = rt::to_q4(bend);
    const rt::Q4 s0{du.w(), du.x(), du.y(), du.z()}, b0{dk.w(), dk.x(), dk.y(), dk.z()};
    CHECK(std::memcmp(&s, &s0, sizeof s) == 0);
    CHECK(std::memcmp(&b, &b0, sizeof b) == 0);
  }
  CHECK(solved > 10000);
  CHECK(refused > 100);
}

// The four-leg form (one leg per lane) must give the same bits per lane, on
// such legs four at a time, and leave exactly the lanes the Eigen form
// refuses (a swing nearly opposite, also left to the one-leg form, does not
// occur in these legs).
TEST(hinge_ik_quads_match_the_eigen_form_bit_for_bit) {
  std::mt19937 rng(29);
  using V = Eigen::Vector3f;
  int solved = 0, refused = 0;
  for (int i = 0; i < 5000; ++i) {
    float rows[5][4][4] = {};  // hip, knee, ankle, goal, axis of four legs
    Eigen::Quaternionf du[4], dk[4];
    bool want[4];
    for (int l = 0; l < 4; ++l) {
      const IkCase leg = random_ik_case(rng, 4 * i + l);
      want[l] = hinge_two_bone_ik_t<float>(leg.hip, leg.knee, leg.ankle, leg.goal, leg.axis, &du[l], &dk[l]);
      const V* v[5] = {&leg.hip, &leg.knee, &leg.ankle, &leg.goal, &leg.axis};
      for (int r = 0; r < 5; ++r)
        for (int e = 0; e < 3; ++e) rows[r][l][e] = (*v[r])[e];
    }
    auto vecs = [&](int r) { return rt::load_vecs4(rows[r][0], rows[r][1], rows[r][2], rows[r][3]); };
    rt::Quats4 swing, bend;
    const int got = rt::hinge_two_bone_ik_quads(vecs(0), vecs(1), vecs(2), vecs(3), vecs(4), &swing, &bend);
    float s[4][4], b[4][4];
    rt::store_quats4(swing, s[0], s[1], s[2], s[3]);
    rt::store_quats4(bend, b[0], b[1], b[2], b[3]);
    for (int l = 0; l < 4; ++l) {
      CHECK(((got >> l) & 1) == (want[l] ? 1 : 0));
      if (!want[l] || !((got >> l) & 1)) {
        ++refused;
        continue;
      }
      ++solved;
      const float s0[4] = {du[l].w(), du[l].x(), du[l].y(), du[l].z()}, b0[4] = {dk[l].w(), dk[l].x(), dk[l].y(), dk[l].z()};
      CHECK(std::memcmp(s[l], s0, sizeof s0) == 0);
      CHECK(std::memcmp(b[l], b0, sizeof b0) == 0);
    }
  }
  CHECK(solved > 10000);
  CHECK(refused > 100);
}
#endif
