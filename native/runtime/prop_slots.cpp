#include "runtime/prop_slots.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/error.h"
#include "runtime/world.h"

namespace mp {

namespace {

std::string cell_name(const Layout& l, int c) {
  return "(" + std::to_string(c % l.width) + ", " + std::to_string(c / l.width) + ")";
}

void check_parts(const Library& lib, const PropInstance& inst, const PropLinks& links, const std::string& where) {
  const int parts = prop_part_count(lib, inst);
  require(static_cast<int>(links.parts.size()) == parts, where + ": links have " + std::to_string(links.parts.size()) +
                                                             " parts, the prop has " + std::to_string(parts));
  const int frames = lib.motion.frame_count();
  for (int p = 0; p < parts; ++p) {
    const PlacedPart& pp = links.parts[static_cast<size_t>(p)];
    require(pp.patch == prop_part_patch(lib, inst, p),
            where + ": part " + std::to_string(p) + " plays patch " + std::to_string(pp.patch) + ", expected " +
                std::to_string(prop_part_patch(lib, inst, p)));
    require(std::isfinite(pp.x) && std::isfinite(pp.y) && std::isfinite(pp.yaw),
            where + ": part " + std::to_string(p) + " has a non-finite pose");
    const Patch& patch = lib.patches[static_cast<size_t>(pp.patch)];
    for (const Connection& cn : patch.connections)
      require(cn.first_sample >= 0 && cn.sample_count >= 0 &&
                  static_cast<size_t>(cn.first_sample) + static_cast<size_t>(cn.sample_count) <= patch.samples.size(),
              "library patch '" + patch.name + "': a connection's samples lie outside the patch's sample list");
    for (const RootSample& rs : patch.samples)
      require(rs.frame >= 0 && rs.frame < frames, "library patch '" + patch.name + "': a root sample plays frame " +
                                                      std::to_string(rs.frame) + " of " + std::to_string(frames));
  }
}

// The tile under `cell` of the layout; throws naming `what` when there is none.
const Patch& tile_of(const Library& lib, const Layout& layout, int cell, const std::string& what) {
  require(cell >= 0 && cell < layout.width * layout.height,
          what + ": cell index " + std::to_string(cell) + " is outside the layout");
  const int t = layout.cells[static_cast<size_t>(cell)].patch;
  require(t >= 0 && t < static_cast<int>(lib.patches.size()), what + ": cell " + cell_name(layout, cell) + " has no tile");
  return lib.patches[static_cast<size_t>(t)];
}

void check_bridges(const Library& lib, const Layout& layout, const PropLinks& links, int parts, const std::string& where) {
  const int frames = lib.motion.frame_count();
  for (size_t b = 0; b < links.bridges.size(); ++b) {
    const Bridge& br = links.bridges[b];
    const std::string bw = where + ": bridge " + std::to_string(b);
    require(br.part >= 0 && br.part < parts, bw + ": part " + std::to_string(br.part) + " out of range");
    const Patch& pp = lib.patches[static_cast<size_t>(links.parts[static_cast<size_t>(br.part)].patch)];
    const auto portals = br.into_patch ? pp.entries.size() : pp.exits.size();
    require(br.portal >= 0 && static_cast<size_t>(br.portal) < portals,
            bw + ": patch " + (br.into_patch ? "entry " : "exit ") + std::to_string(br.portal) + " out of range");
    const Patch& tile = tile_of(lib, layout, br.cell, bw);
    require(br.tile_conn >= 0 && static_cast<size_t>(br.tile_conn) < tile.connections.size(),
            bw + ": tile connection " + std::to_string(br.tile_conn) + " out of range");
    if (br.into_patch)
      require(br.tile_entry >= 0 && static_cast<size_t>(br.tile_entry) < tile.entries.size(),
              bw + ": tile entry " + std::to_string(br.tile_entry) + " out of range");
    require(!br.samples.empty(), bw + ": no samples");
    for (const RootSample& rs : br.samples)
      require(rs.frame >= 0 && rs.frame < frames && std::isfinite(rs.x) && std::isfinite(rs.y) && std::isfinite(rs.yaw),
              bw + ": a sample plays frame " + std::to_string(rs.frame) + " of " + std::to_string(frames) +
                  " or is not finite");
  }
}

void check_links(const Library& lib, const Layout& layout, const PropInstance& inst, const PropLinks& links) {
  const std::string where = "prop '" + inst.name + "'";
  check_parts(lib, inst, links, where);
  check_bridges(lib, layout, links, prop_part_count(lib, inst), where);
  require(links.blocked_cell.size() == links.blocked_conn.size(), where + ": blocked cell and connection lists differ in length");
  for (size_t b = 0; b < links.blocked_cell.size(); ++b) {
    const Patch& tile = tile_of(lib, layout, links.blocked_cell[b], where + ": blocked connection");
    require(links.blocked_conn[b] >= 0 && static_cast<size_t>(links.blocked_conn[b]) < tile.connections.size(),
            where + ": blocked connection " + std::to_string(links.blocked_conn[b]) + " out of range");
  }
}

}  // namespace

void PropSlots::add(const Library& lib, const Layout& layout, int instance, const PropInstance& inst, PropLinks links) {
  check_links(lib, layout, inst, links);
  PropSlot s;
  s.instance = instance;
  s.inst = inst;
  s.links = std::move(links);
  const double cell_size = layout.cell_size;
  for (const PlacedPart& pp : s.links.parts) {
    const Patch& p = lib.patches[static_cast<size_t>(pp.patch)];
    const double cx = 0.5 * p.size_x, cy = 0.5 * p.size_y;
    // The cell under the part's centre (the nearest one if it overhangs the
    // grid): the neighbourhood avoidance and encounters look at.
    const double wx = pp.x + std::cos(pp.yaw) * cx - std::sin(pp.yaw) * cy;
    const double wy = pp.y + std::sin(pp.yaw) * cx + std::cos(pp.yaw) * cy;
    const double fi = std::floor((wx - layout.origin_x) / cell_size), fj = std::floor((wy - layout.origin_y) / cell_size);
    const int i = static_cast<int>(std::max(0.0, std::min(fi, layout.width - 1.0)));
    const int j = static_cast<int>(std::max(0.0, std::min(fj, layout.height - 1.0)));
    s.part_cell.push_back(layout.index(i, j));
  }
  slots_.push_back(std::move(s));
  active_[static_cast<size_t>(instance)] = static_cast<int>(slots_.size()) - 1;
}

std::map<int, std::vector<std::int32_t>> PropSlots::blocked(const World& w) const {
  std::map<int, std::vector<std::int32_t>> out;
  for (const PropSlot& sl : slots_) {
    if (sl.retired || sl.dead) continue;
    for (size_t b = 0; b < sl.links.blocked_cell.size(); ++b) {
      const int c = sl.links.blocked_cell[b];
      if (c < 0 || c >= w.cell_count() || !w.has_table(c)) continue;
      if (sl.links.blocked_conn[b] < 0 || static_cast<size_t>(sl.links.blocked_conn[b]) >= w.patch(c).connections.size()) continue;
      out[c].push_back(sl.links.blocked_conn[b]);
    }
  }
  for (auto& [c, list] : out) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
  }
  return out;
}

int PropSlots::build_graph(const World& w, int first) {
  const int total = number_states(w.library(), first);
  index_edges(collect_edges(w), first, total);
  return total;
}

int PropSlots::number_states(const Library& lib, int first) {
  // Prop states after the tile states: per live slot and part, entries then exits.
  int next = first;
  pslot_.clear();
  ppart_.clear();
  pportal_.clear();
  pexit_.clear();
  for (int si = 0; si < slot_count(); ++si) {
    PropSlot& sl = slots_[static_cast<size_t>(si)];
    sl.entry_base.assign(sl.links.parts.size(), -1);
    sl.exit_base.assign(sl.links.parts.size(), -1);
    if (sl.dead) continue;
    for (size_t p = 0; p < sl.links.parts.size(); ++p) {
      const Patch& patch_p = lib.patches[static_cast<size_t>(sl.links.parts[p].patch)];
      for (int pass = 0; pass < 2; ++pass) {
        const int count = static_cast<int>(pass == 0 ? patch_p.entries.size() : patch_p.exits.size());
        (pass == 0 ? sl.entry_base : sl.exit_base)[p] = next;
        for (int i = 0; i < count; ++i) {
          pslot_.push_back(si);
          ppart_.push_back(static_cast<std::int32_t>(p));
          pportal_.push_back(i);
          pexit_.push_back(static_cast<std::uint8_t>(pass));
        }
        next += count;
      }
    }
  }
  return next;
}

std::vector<std::pair<std::int32_t, PropEdge>> PropSlots::collect_edges(const World& w) {
  std::vector<std::pair<std::int32_t, PropEdge>> edges;
  idle_bridges_ = 0;
  for (int si = 0; si < slot_count(); ++si) {
    if (slots_[static_cast<size_t>(si)].dead) continue;
    bridge_edges(w, si, edges);
    patch_edges(w, si, edges);
  }
  return edges;
}

void PropSlots::bridge_edges(const World& w, int si, std::vector<std::pair<std::int32_t, PropEdge>>& edges) {
  const PropSlot& sl = slots_[static_cast<size_t>(si)];
  for (size_t bi = 0; bi < sl.links.bridges.size(); ++bi) {
    const Bridge& b = sl.links.bridges[bi];
    PropEdge e;
    e.move.cell = b.cell;
    e.move.conn = static_cast<std::int32_t>(bi);
    e.move.slot = si;
    e.move.part = b.part;
    if (b.into_patch) {
      if (sl.retired) continue;  // nobody enters a moved prop's old place
      e.move.kind = SegKind::BridgeIn;
      if (!w.present(b.cell) || !w.has_table(b.cell) || static_cast<size_t>(b.tile_entry) >= w.patch(b.cell).entries.size() ||
          !w.live(b.cell, b.tile_entry)) {
        ++idle_bridges_;
        continue;
      }
      e.to = w.prop_entry_state(si, b.part, b.portal);
      edges.push_back({w.state(b.cell, b.tile_entry), e});
    } else {
      e.move.kind = SegKind::BridgeOut;
      e.to = w.destination(e.move);
      // The bridge ends on the tile connection's exit: that side must be open.
      if (e.to >= 0) {
        const Patch& tp = w.patch(b.cell);
        const Side side = tp.exits[static_cast<size_t>(tp.connections[static_cast<size_t>(b.tile_conn)].exit)].side;
        const int c2 = w.state_cell(e.to);
        if (!(side_bit(side) & w.mask(b.cell)) || !w.live(c2, e.to - w.state(c2, 0))) e.to = -1;
      }
      if (e.to < 0) {
        ++idle_bridges_;
        continue;
      }
      edges.push_back({w.prop_exit_state(si, b.part, b.portal), e});
    }
  }
}

void PropSlots::patch_edges(const World& w, int si, std::vector<std::pair<std::int32_t, PropEdge>>& edges) const {
  const PropSlot& sl = slots_[static_cast<size_t>(si)];
  for (size_t p = 0; p < sl.links.parts.size(); ++p) {
    const int pi = sl.links.parts[p].patch;
    const Patch& patch_p = w.library().patches[static_cast<size_t>(pi)];
    for (size_t k = 0; k < patch_p.connections.size(); ++k) {
      const Connection& cn = patch_p.connections[k];
      if (cn.entry < 0 || static_cast<size_t>(cn.entry) >= patch_p.entries.size() || cn.exit < 0 ||
          static_cast<size_t>(cn.exit) >= patch_p.exits.size() || cn.sample_count <= 0)
        continue;
      PropEdge e;
      e.move.kind = SegKind::Patch;
      e.move.cell = sl.part_cell[p];
      e.move.patch = pi;
      e.move.conn = static_cast<std::int32_t>(k);
      e.move.slot = si;
      e.move.part = static_cast<std::int32_t>(p);
      e.to = w.destination(e.move);
      edges.push_back({w.prop_entry_state(si, static_cast<int>(p), cn.entry), e});
    }
  }
}

void PropSlots::EdgeIndex::build(const std::vector<std::int32_t>& states, int first, int total) {
  // states: the source (or target) of every edge, in edge order.
  tiles.clear();
  for (std::int32_t s : states)
    if (s < first) tiles.push_back(s);
  std::sort(tiles.begin(), tiles.end());
  tiles.erase(std::unique(tiles.begin(), tiles.end()), tiles.end());
  begin.assign(tiles.size() + static_cast<size_t>(total - first) + 1, 0);
  auto slot = [&](std::int32_t s) {
    return s >= first ? tiles.size() + static_cast<size_t>(s - first)
                      : static_cast<size_t>(std::lower_bound(tiles.begin(), tiles.end(), s) - tiles.begin());
  };
  for (std::int32_t s : states) ++begin[slot(s) + 1];
  for (size_t k = 0; k + 1 < begin.size(); ++k) begin[k + 1] += begin[k];
}

void PropSlots::index_edges(std::vector<std::pair<std::int32_t, PropEdge>> edges, int first, int state_total) {
  // Grouped by source state (stable: link order within a state).
  std::stable_sort(edges.begin(), edges.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::int32_t> from, to;
  from.reserve(edges.size());
  to.reserve(edges.size());
  xout_.clear();
  xout_.reserve(edges.size());
  for (const auto& [f, e] : edges) {
    from.push_back(f);
    to.push_back(e.to);
    xout_.push_back(e);
  }
  first_ = first;
  out_.build(from, first_, state_total);
  in_.build(to, first_, state_total);
  // Sources into each target in edge order (as a counting sort by target).
  xin_.assign(edges.size(), 0);
  std::vector<std::int32_t> fill(in_.begin.begin(), in_.begin.end() - 1);
  for (size_t i = 0; i < edges.size(); ++i) {
    const std::int32_t s = to[i];
    const size_t k = s >= first_ ? in_.tiles.size() + static_cast<size_t>(s - first_)
                                 : static_cast<size_t>(std::lower_bound(in_.tiles.begin(), in_.tiles.end(), s) -
                                                       in_.tiles.begin());
    xin_[static_cast<size_t>(fill[k]++)] = from[i];
  }
}

}  // namespace mp
