#pragma once
// Synthetic props for the runtime tests, on the synthetic walking library
// (runtime_synthetic.h), with hand-made PropLinks (no bridge search):
//   * a "seat": a 0.8 m Prop patch with one entry and one exit on its south
//     face (walk in to the centre, stay 60 or 120 frames on the spot, walk out);
//   * a "row": lower end, middle, upper end 1 m parts along +X, crossed on
//     the line y = 0.5 both ways (entry/exit 0 = direction +, 1 = -).
// Bridges are straight walks between a tile portal and a patch portal in
// the world frame; blocked = tile connections with a root sample inside a
// part's box.
#include <cmath>
#include <stdexcept>
#include <vector>

#include "library/layout.h"
#include "library/patch.h"
#include "library/prop_links.h"
#include "runtime_synthetic.h"

namespace mp_test {

constexpr float kStep = 1.25f / 30.f;  // walking speed of the synthetic library [m per frame]

// Straight samples from a (inclusive) to b (exclusive), heading along the line.
inline void line_samples(std::vector<mp::RootSample>& out, double ax, double ay, double bx, double by, int& frame) {
  const double len = std::hypot(bx - ax, by - ay);
  const int n = std::max(2, static_cast<int>(std::lround(len / kStep)));
  const float yaw = static_cast<float>(std::atan2(by - ay, bx - ax));
  for (int i = 0; i < n; ++i) {
    mp::RootSample s;
    s.frame = frame;
    frame = (frame + 1) % 64;
    s.x = static_cast<float>(ax + (bx - ax) * i / n);
    s.y = static_cast<float>(ay + (by - ay) * i / n);
    s.yaw = yaw;
    out.push_back(s);
  }
}

inline mp::Portal face_portal(int face, float x, float y, float heading, int partner = -1) {
  mp::Portal p;
  p.side = mp::Side::Face;
  p.face = face;
  p.x = x;
  p.y = y;
  p.heading = heading;
  p.pose_frame = 0;
  p.partner = partner;
  return p;
}

// Adds the seat (index returned) to `lib`.
inline int add_seat(mp::Library& lib) {
  using namespace mp;
  Patch p;
  p.name = "seat";
  p.kind = PatchKind::Prop;
  p.motion_type = "sit";
  p.size_x = p.size_y = 0.8f;
  p.size_z = 1.0f;
  p.entries.push_back(face_portal(0, 0.4f, 0.f, 1.5707963f));
  p.exits.push_back(face_portal(0, 0.4f, 0.f, -1.5707963f));
  for (int stay : {60, 120}) {
    Connection cn;
    cn.entry = cn.exit = 0;
    cn.first_sample = static_cast<int>(p.samples.size());
    int frame = 5;
    line_samples(p.samples, 0.4, 0.0, 0.4, 0.4, frame);
    for (int i = 0; i < stay; ++i) {
      RootSample s;
      s.frame = frame;  // consecutive capture frames (a held frame would be a jump every frame)
      frame = (frame + 1) % 64;
      s.x = s.y = 0.4f;
      s.yaw = i < stay / 2 ? 1.5707963f : -1.5707963f;
      p.samples.push_back(s);
    }
    line_samples(p.samples, 0.4, 0.4, 0.4, 0.0, frame);
    cn.sample_count = static_cast<int>(p.samples.size()) - cn.first_sample;
    cn.jumps = 2;
    p.connections.push_back(cn);
  }
  lib.patches.push_back(p);
  return static_cast<int>(lib.patches.size()) - 1;
}

// Adds lower end, middle, upper end (index of the lower end returned).
inline int add_row(mp::Library& lib) {
  using namespace mp;
  const int first = static_cast<int>(lib.patches.size());
  for (int k = 0; k < 3; ++k) {
    Patch p;
    p.name = k == 0 ? "row_lower" : k == 1 ? "row_middle" : "row_upper";
    p.kind = k == 1 ? PatchKind::ExtensibleMiddle : PatchKind::ExtensibleEnd;
    p.motion_type = "hop";
    p.size_x = p.size_y = 1.0f;
    p.size_z = 1.0f;
    p.entries.push_back(face_portal(3, 0.f, 0.5f, 0.f));           // direction + from the west face
    p.entries.push_back(face_portal(1, 1.f, 0.5f, 3.1415927f));    // direction - from the east face
    p.exits.push_back(face_portal(1, 1.f, 0.5f, 0.f, k == 2 ? -1 : 0));
    p.exits.push_back(face_portal(3, 0.f, 0.5f, 3.1415927f, k == 0 ? -1 : 1));
    for (int d = 0; d < 2; ++d) {
      Connection cn;
      cn.entry = cn.exit = d;
      cn.first_sample = static_cast<int>(p.samples.size());
      int frame = 3 + 7 * d;
      if (d == 0) line_samples(p.samples, 0, 0.5, 1, 0.5, frame);
      else line_samples(p.samples, 1, 0.5, 0, 0.5, frame);
      cn.sample_count = static_cast<int>(p.samples.size()) - cn.first_sample;
      p.connections.push_back(cn);
    }
    lib.patches.push_back(p);
  }
  return first;
}

inline mp::Library props_library(int* seat, int* row) {
  mp::Library lib = synthetic_library();
  *seat = add_seat(lib);
  *row = add_row(lib);
  return lib;
}

// Tile connection of `tile` from entry e to exit x, -1 if none.
inline int find_conn(const mp::Patch& tile, int e, int x) {
  for (size_t k = 0; k < tile.connections.size(); ++k)
    if (tile.connections[k].entry == e && tile.connections[k].exit == x) return static_cast<int>(k);
  return -1;
}

inline void world_of(const mp::PlacedPart& pp, float px, float py, double& x, double& y) {
  x = pp.x + std::cos(pp.yaw) * px - std::sin(pp.yaw) * py;
  y = pp.y + std::sin(pp.yaw) * px + std::cos(pp.yaw) * py;
}

// Bridge from tile state (cell, entry) to patch entry `portal` of `part`.
inline mp::Bridge bridge_in(const mp::Library& lib, const mp::Layout& L, const mp::PropLinks& links, int cell, int entry,
                            int part, int portal) {
  const mp::Patch& tile = lib.patches[static_cast<size_t>(L.cells[static_cast<size_t>(cell)].patch)];
  const double s = tile.size_x;
  const double cx = L.origin_x + (cell % L.width) * s, cy = L.origin_y + (cell / L.width) * s;
  const mp::Portal& te = tile.entries[static_cast<size_t>(entry)];
  const mp::PlacedPart& pp = links.parts[static_cast<size_t>(part)];
  const mp::Portal& pe = lib.patches[static_cast<size_t>(pp.patch)].entries[static_cast<size_t>(portal)];
  double bx, by;
  world_of(pp, pe.x, pe.y, bx, by);
  mp::Bridge b;
  b.into_patch = true;
  b.cell = cell;
  b.tile_entry = entry;
  b.tile_conn = 0;
  for (size_t k = 0; k < tile.connections.size(); ++k)
    if (tile.connections[k].entry == entry) b.tile_conn = static_cast<int>(k);
  b.part = part;
  b.portal = portal;
  int frame = (cell * 7 + entry) % 64;
  line_samples(b.samples, cx + te.x, cy + te.y, bx, by, frame);
  return b;
}

// Bridge from patch exit `portal` of `part` to where tile connection k of cell ends.
inline mp::Bridge bridge_out(const mp::Library& lib, const mp::Layout& L, const mp::PropLinks& links, int part, int portal,
                             int cell, int k) {
  const mp::Patch& tile = lib.patches[static_cast<size_t>(L.cells[static_cast<size_t>(cell)].patch)];
  const double s = tile.size_x;
  const double cx = L.origin_x + (cell % L.width) * s, cy = L.origin_y + (cell / L.width) * s;
  const mp::Portal& tx = tile.exits[static_cast<size_t>(tile.connections[static_cast<size_t>(k)].exit)];
  const mp::PlacedPart& pp = links.parts[static_cast<size_t>(part)];
  const mp::Portal& px = lib.patches[static_cast<size_t>(pp.patch)].exits[static_cast<size_t>(portal)];
  double ax, ay;
  world_of(pp, px.x, px.y, ax, ay);
  mp::Bridge b;
  b.into_patch = false;
  b.cell = cell;
  b.tile_conn = k;
  b.part = part;
  b.portal = portal;
  int frame = (cell * 3 + k) % 64;
  line_samples(b.samples, ax, ay, cx + tx.x, cy + tx.y, frame);
  return b;
}

// Blocked: tile connections of every cell with a root sample inside a part's box.
inline void block_under_parts(const mp::Library& lib, const mp::Layout& L, mp::PropLinks& links) {
  for (int c = 0; c < static_cast<int>(L.cells.size()); ++c) {
    if (L.cells[static_cast<size_t>(c)].type == mp::CellType::Empty) continue;
    const mp::Patch& tile = lib.patches[static_cast<size_t>(L.cells[static_cast<size_t>(c)].patch)];
    const double cx = L.origin_x + (c % L.width) * tile.size_x, cy = L.origin_y + (c / L.width) * tile.size_x;
    for (size_t k = 0; k < tile.connections.size(); ++k) {
      const mp::Connection& cn = tile.connections[k];
      bool hit = false;
      for (int i = 0; i < cn.sample_count && !hit; ++i) {
        const mp::RootSample& rs = tile.samples[static_cast<size_t>(cn.first_sample + i)];
        for (const mp::PlacedPart& pp : links.parts) {
          const mp::Patch& p = lib.patches[static_cast<size_t>(pp.patch)];
          const double dx = cx + rs.x - pp.x, dy = cy + rs.y - pp.y;
          const double u = std::cos(pp.yaw) * dx + std::sin(pp.yaw) * dy, v = -std::sin(pp.yaw) * dx + std::cos(pp.yaw) * dy;
          if (u > 0 && v > 0 && u < p.size_x && v < p.size_y) hit = true;
        }
      }
      if (hit) {
        links.blocked_cell.push_back(c);
        links.blocked_conn.push_back(static_cast<int>(k));
      }
    }
  }
}

// Seat links for a seat centred on (inst.x, inst.y) (yaw 0) inside one cell:
// bridges in from that cell's south-side entries, bridges out onto its
// connections that leave through the south side. Throws when the cell is
// off the floor or on the southmost row.
inline mp::PropLinks seat_links(const mp::Library& lib, const mp::Layout& L, const mp::PropInstance& inst) {
  mp::PropLinks links;
  mp::PlacedPart pp;
  pp.patch = inst.patch;
  pp.x = inst.x - 0.4;
  pp.y = inst.y - 0.4;
  links.parts.push_back(pp);
  const double s = lib.patches[0].size_x;
  const int i = static_cast<int>(std::floor((inst.x - L.origin_x) / s)), j = static_cast<int>(std::floor((inst.y - L.origin_y) / s));
  if (!L.inside(i, j) || j < 1 || L.at(i, j).type == mp::CellType::Empty)
    throw std::runtime_error("seat '" + inst.name + "' is not on the floor (synthetic connector)");
  const int cell = L.index(i, j);
  const mp::Patch& tile = lib.patches[0];
  for (int e = 0; e < 3; ++e) links.bridges.push_back(bridge_in(lib, L, links, cell, e, 0, 0));  // south entries
  for (size_t k = 0; k < tile.connections.size(); ++k) {
    const mp::Connection& cn = tile.connections[k];
    if (tile.exits[static_cast<size_t>(cn.exit)].side == mp::Side::South && cn.entry >= 3 && cn.entry < 6)  // from the east side
      links.bridges.push_back(bridge_out(lib, L, links, 0, 0, cell, static_cast<int>(k)));
  }
  block_under_parts(lib, L, links);
  return links;
}

}  // namespace mp_test
