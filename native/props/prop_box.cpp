#include "props/prop_box.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <vector>

#include "common/error.h"
#include "tiles/ground_path.h"

namespace mp::props {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

void PropBox::validate(const std::string& what) const {
  const double v[7] = {cx, cy, cz, sx, sy, sz, yaw};
  for (double x : v) require(std::isfinite(x), what + ": every value must be a finite number");
  for (double s : {sx, sy, sz})
    require(s > 0.0 && s <= 100.0, what + ": sizes must be in (0, 100] m (got " + format_box(*this) + ")");
}

Ground2 to_box(const PropBox& box, double x, double y) {
  const double c = std::cos(box.yaw), s = std::sin(box.yaw);
  const double dx = x - box.cx, dy = y - box.cy;
  return {c * dx + s * dy + 0.5 * box.sx, -s * dx + c * dy + 0.5 * box.sy};
}

Ground2 from_box(const PropBox& box, double bx, double by) {
  const double c = std::cos(box.yaw), s = std::sin(box.yaw);
  const double dx = bx - 0.5 * box.sx, dy = by - 0.5 * box.sy;
  return {box.cx + c * dx - s * dy, box.cy + s * dx + c * dy};
}

double heading_to_box(const PropBox& box, double heading) { return wrap_angle(heading - box.yaw); }
double heading_from_box(const PropBox& box, double heading) { return wrap_angle(heading + box.yaw); }

bool in_footprint(const PropBox& box, Ground2 b, double margin) {
  return b.x >= -margin && b.x <= box.sx + margin && b.y >= -margin && b.y <= box.sy + margin;
}

Ground2 face_normal(int face) {
  switch (face) {
    case 0: return {0, -1};
    case 1: return {1, 0};
    case 2: return {0, 1};
    case 3: return {-1, 0};
    default: fail("face_normal: side face index must be 0..3, not " + std::to_string(face));
  }
}

PropBox parse_box(const std::string& text) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    while (end && *end == ' ') ++end;
    require(!item.empty() && end && *end == '\0',
            "box '" + text + "': '" + item + "' is not a number (expected CX,CY,CZ,SX,SY,SZ,YAW_DEGREES)");
    v.push_back(x);
  }
  require(v.size() == 7, "box '" + text + "': expected 7 comma-separated numbers CX,CY,CZ,SX,SY,SZ,YAW_DEGREES, got " +
                             std::to_string(v.size()));
  PropBox b{v[0], v[1], v[2], v[3], v[4], v[5], v[6] * kPi / 180.0};
  b.validate("box '" + text + "'");
  return b;
}

std::string format_box(const PropBox& b) {
  char buf[200];
  std::snprintf(buf, sizeof buf, "%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.2f", b.cx, b.cy, b.cz, b.sx, b.sy, b.sz,
                b.yaw * 180.0 / kPi);
  return buf;
}

}  // namespace mp::props
