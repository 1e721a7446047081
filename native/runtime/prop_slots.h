#pragma once
// The prop half of a World (world.h): the slots props live in, the planning
// states they add after the tile states (per live slot and part its entries,
// then its exits) and the prop moves between states (bridges in and out,
// patch connections), indexed by source and by destination state.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include "library/layout.h"
#include "library/patch.h"
#include "library/prop_links.h"
#include "runtime/moves.h"

namespace mp {

class World;

// One prop as the world holds it. Layout prop i lives in slot
// active_slot(i); move_prop makes a new slot and, when characters are still
// inside, keeps the old one "retired" (no bridge in, the rest playable)
// until they have left; then it is "dead" (no states). Slots are never
// renumbered, so a character's Move stays valid.
struct PropSlot {
  int instance = -1;
  bool retired = false, dead = false;
  PropInstance inst;
  PropLinks links;
  std::vector<std::int32_t> part_cell;  // cell under each part's centre (-1 off the grid)
  std::vector<std::int32_t> entry_base, exit_base;  // per part: state id of entry / exit 0 (current build)
};

// A prop move out of a state and the state it leads to.
struct PropEdge {
  Move move;
  std::int32_t to = -1;
};

class PropSlots {
 public:
  // `props` layout props, none placed yet.
  void reset(int props) { active_.assign(static_cast<size_t>(props), -1); }
  // Checks `links` against the library and layout (throws mp::Error naming
  // the prop) and places them in a new slot, the active one of `instance`.
  void add(const Library& lib, const Layout& layout, int instance, const PropInstance& inst, PropLinks links);
  // Marks slot s retired (characters still inside) or dead.
  void retire(int s, bool keep_playable) { (keep_playable ? slots_[static_cast<size_t>(s)].retired : slots_[static_cast<size_t>(s)].dead) = true; }
  void kill(int s) { slots_[static_cast<size_t>(s)].dead = true; }

  int slot_count() const { return static_cast<int>(slots_.size()); }
  const PropSlot& slot(int s) const { return slots_[static_cast<size_t>(s)]; }
  int active_slot(int instance) const { return active_[static_cast<size_t>(instance)]; }

  // Tile connections blocked by live, active slots: per cell (with a
  // table, valid connection index) the sorted, unique list.
  std::map<int, std::vector<std::int32_t>> blocked(const World& w) const;
  // Numbers the prop states from `first` (the tile state count) and the
  // edges between states of `w` (whose tile tables are built). Returns the
  // total state count.
  int build_graph(const World& w, int first);

  // Prop state s (>= first): slot, part, portal, exit or entry.
  int state_slot(int i) const { return pslot_[static_cast<size_t>(i)]; }
  int state_part(int i) const { return ppart_[static_cast<size_t>(i)]; }
  int state_portal(int i) const { return pportal_[static_cast<size_t>(i)]; }
  bool state_is_exit(int i) const { return pexit_[static_cast<size_t>(i)] != 0; }
  // Edges out of state s: [out_range(s).first, .second) of out(); sources
  // of the edges into s: in_range(s) of in(). Indexed by prop state and by
  // the few tile states with prop edges (no per-tile-state arrays).
  std::pair<std::int32_t, std::int32_t> out_range(int s) const { return out_.range(s, first_); }
  std::pair<std::int32_t, std::int32_t> in_range(int s) const { return in_.range(s, first_); }
  const std::vector<PropEdge>& out() const { return xout_; }
  const std::vector<std::int32_t>& in() const { return xin_; }
  // Tile states with prop edges out of them (bridges in start there) and into them, ascending.
  const std::vector<std::int32_t>& tile_sources() const { return out_.tiles; }
  const std::vector<std::int32_t>& tile_targets() const { return in_.tiles; }
  // Bytes of the edge index.
  std::int64_t index_bytes() const { return out_.bytes() + in_.bytes(); }
  int idle_bridges() const { return idle_bridges_; }

 private:
  int number_states(const Library& lib, int first);
  // Every prop edge with its source state, in slot and link order.
  std::vector<std::pair<std::int32_t, PropEdge>> collect_edges(const World& w);
  void bridge_edges(const World& w, int si, std::vector<std::pair<std::int32_t, PropEdge>>& edges);
  void patch_edges(const World& w, int si, std::vector<std::pair<std::int32_t, PropEdge>>& edges) const;
  void index_edges(std::vector<std::pair<std::int32_t, PropEdge>> edges, int first, int state_total);

  std::vector<PropSlot> slots_;
  std::vector<std::int32_t> active_;                   // layout prop -> slot
  std::vector<std::int32_t> pslot_, ppart_, pportal_;  // per prop state
  std::vector<std::uint8_t> pexit_;
  // Offsets of one direction's edges: the tile states that have some
  // (ascending), then every prop state (ids from `first`).
  struct EdgeIndex {
    std::vector<std::int32_t> tiles, begin;  // begin: tiles + prop states + 1
    std::pair<std::int32_t, std::int32_t> range(int s, int first) const {
      std::size_t k;
      if (s >= first) {
        k = tiles.size() + static_cast<std::size_t>(s - first);
      } else {
        auto it = std::lower_bound(tiles.begin(), tiles.end(), s);
        if (it == tiles.end() || *it != s) return {0, 0};
        k = static_cast<std::size_t>(it - tiles.begin());
      }
      return {begin[k], begin[k + 1]};
    }
    std::int64_t bytes() const { return static_cast<std::int64_t>((tiles.size() + begin.size()) * sizeof(std::int32_t)); }
    void build(const std::vector<std::int32_t>& states, int first, int total);
  };
  int first_ = 0;  // first prop state
  EdgeIndex out_, in_;
  std::vector<PropEdge> xout_;
  std::vector<std::int32_t> xin_;  // sources of the prop edges into each state
  int idle_bridges_ = 0;
};

}  // namespace mp
