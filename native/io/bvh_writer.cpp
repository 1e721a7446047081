// BVH writer: the inverse of the reader for the database's own channel layout
// and position rule, so that write -> read reproduces the data.
#include <charconv>
#include <cmath>

#include "common/error.h"
#include "common/file_io.h"
#include "io/bvh.h"

namespace mp {
namespace {

void append_number(std::string& out, double v) {
  if (std::abs(v) < 1e-300) v = 0.0;  // no "-0" or denormal noise
  char buf[32];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip form
  out.append(buf, ptr);
}

void append_vec(std::string& out, const Vec3& v, double inv_scale) {
  for (int i = 0; i < 3; ++i) {
    out += ' ';
    append_number(out, v[i] * inv_scale);
  }
}

void write_joint(std::string& out, const Skeleton& skel, const std::vector<std::vector<int>>& kids, int j, int depth,
                 double inv_scale) {
  const std::string indent(static_cast<size_t>(depth), '\t');
  const Joint& joint = skel.joints[j];
  out += indent + (j == 0 ? "ROOT " : "JOINT ") + joint.name + "\n" + indent + "{\n";
  out += indent + "\tOFFSET";
  append_vec(out, joint.offset, inv_scale);
  out += "\n" + indent + "\tCHANNELS " + std::to_string(joint.channels.size());
  for (Channel c : joint.channels) out += std::string(" ") + channel_name(c);
  out += "\n";
  for (int k : kids[j]) write_joint(out, skel, kids, k, depth + 1, inv_scale);
  if (joint.has_end_site) {
    out += indent + "\tEnd Site\n" + indent + "\t{\n" + indent + "\t\tOFFSET";
    append_vec(out, joint.end_site, inv_scale);
    out += "\n" + indent + "\t}\n";
  }
  out += indent + "}\n";
}

}  // namespace

std::string format_bvh(const Database& db, int first, int count, double scale) {
  require(scale > 0.0 && std::isfinite(scale), "scale must be positive");
  require(first >= 0 && count > 0 && first + count <= db.frame_count(), "frame range out of bounds");
  const Skeleton& skel = db.skeleton;
  skel.validate();
  const double inv = 1.0 / scale;
  std::string out = "HIERARCHY\n";
  write_joint(out, skel, skel.children(), 0, 0, inv);
  out += "MOTION\nFrames: " + std::to_string(count) + "\nFrame Time: ";
  append_number(out, 1.0 / db.fps);
  out += "\n";
  const int n = skel.size();
  std::vector<int> axes(n * 3), rot_count(n);
  for (int j = 0; j < n; ++j) rot_count[j] = skel.joints[j].rotation_order(&axes[j * 3]);
  out.reserve(out.size() + static_cast<size_t>(count) * skel.channel_count() * 12);
  for (int f = first; f < first + count; ++f) {
    bool first_value = true;
    for (int j = 0; j < n; ++j) {
      const Joint& joint = skel.joints[j];
      double angles[3] = {0, 0, 0};
      if (rot_count[j] == 3) {
        euler_from_quat(load_quat(db.rotation(f, j)), &axes[j * 3], angles);
      } else if (rot_count[j] > 0) {
        // Fewer than three rotation channels can only hold rotations about
        // those axes; write the angle of each single-axis part.
        const Quat q = load_quat(db.rotation(f, j));
        const Eigen::AngleAxisd aa(q);
        for (int r = 0; r < rot_count[j]; ++r) angles[r] = aa.angle() * aa.axis()[axes[j * 3 + r]];
      }
      int r = 0;
      const double* t = db.translation(f, j);
      for (Channel c : joint.channels) {
        double v;
        if (is_position(c)) {
          const int a = channel_axis(c);
          v = db.position_mode == PositionMode::Replace ? t[a] : t[a] - joint.offset[a];
          v *= inv;
        } else {
          v = angles[r++] * (180.0 / M_PI);
        }
        if (!first_value) out += ' ';
        first_value = false;
        append_number(out, v);
      }
    }
    out += '\n';
  }
  return out;
}

void write_bvh(const Database& db, const std::string& path, int take, double scale) {
  int first = 0, count = db.frame_count();
  if (take >= 0) {
    require(take < static_cast<int>(db.takes.size()), "take index out of range");
    first = db.takes[take].first_frame;
    count = db.takes[take].frame_count;
  }
  write_file_atomically(path, format_bvh(db, first, count, scale));
}

}  // namespace mp
