#include "runtime/prop_reach.h"

#include <initializer_list>
#include <string>
#include <utility>

#include "common/error.h"

namespace mp {

namespace {

bool side_open(const World& w, int cell, Side side) {
  return side != Side::Face && (w.mask(cell) & (1 << static_cast<int>(side))) != 0;
}

void count_in(const World& w, int slot, const Bridge& b, PropReach& r) {
  ++r.bridges_in;
  const int cells = w.cell_count();
  if (b.cell < 0 || b.cell >= cells || !w.present(b.cell) || !w.has_table(b.cell) ||
      static_cast<size_t>(b.tile_entry) >= w.patch(b.cell).entries.size())
    ++r.in_off_floor;
  else if (w.effective(b.cell) == CellType::Forbidden)
    ++r.in_forbidden;
  else if (!w.live(b.cell, b.tile_entry))
    ++r.in_closed;
  else if (!w.safe(w.state(b.cell, b.tile_entry)))
    ++r.in_unsafe_floor;
  else if (const int ps = w.prop_entry_state(slot, b.part, b.portal); ps < 0 || !w.safe(ps))
    ++r.in_unsafe_entry;
  else
    ++r.in_usable;
}

void count_out(const World& w, int slot, int index, const Bridge& b, PropReach& r) {
  ++r.bridges_out;
  Move m;
  m.kind = SegKind::BridgeOut;
  m.cell = b.cell;
  m.conn = index;
  m.slot = slot;
  m.part = b.part;
  const int to = w.destination(m);
  bool open = to >= 0;
  if (open) {
    const Patch& tp = w.patch(b.cell);
    const Side side = tp.exits[static_cast<size_t>(tp.connections[static_cast<size_t>(b.tile_conn)].exit)].side;
    const int c2 = w.state_cell(to);
    open = side_open(w, b.cell, side) && w.live(c2, to - w.state(c2, 0));
  }
  if (!open)
    ++r.out_nowhere;
  else if (w.effective(w.state_cell(to)) == CellType::Forbidden)
    ++r.out_forbidden;
  else if (!w.safe(to))
    ++r.out_unsafe;
  else
    ++r.out_usable;
}

std::string n_of(std::int32_t n, const char* what) { return std::to_string(n) + " " + what; }

// The reasons of one direction, e.g. "3 on forbidden cells, 2 at dead ends".
std::string list_reasons(std::initializer_list<std::pair<std::int32_t, const char*>> parts) {
  std::string s;
  for (const auto& p : parts) {
    if (p.first == 0) continue;
    if (!s.empty()) s += ", ";
    s += n_of(p.first, p.second);
  }
  return s;
}

void explain(const PropInstance& inst, PropReach& r) {
  const std::string who = "prop '" + (inst.name.empty() ? std::string("(unnamed)") : inst.name) + "'";
  if (r.usable()) return;
  if (r.bridges_in == 0 || r.bridges_out == 0) {
    r.problem = who + " cannot be used: " + n_of(r.bridges_in, "bridges in") + ", " + n_of(r.bridges_out, "out") +
                " (the connect step found none; its report says why)";
    r.advice = "see the connect report of this prop";
    return;
  }
  if (r.in_usable == 0) {
    std::string why = who + " cannot be reached: none of its " + n_of(r.bridges_in, "bridges in") +
                      " starts on floor a character walks and leads back out (" +
                      list_reasons({{r.in_off_floor, "start off the floor"},
                                    {r.in_forbidden, "start on forbidden cells"},
                                    {r.in_closed, "start at a closed side of their cell"},
                                    {r.in_unsafe_floor, "start at dead ends of the floor"},
                                    {r.in_unsafe_entry, "enter where no bridge out reaches safe floor"}}) +
                      ")";
    if (r.out_usable == 0)
      why += "; of its " + n_of(r.bridges_out, "bridges out") + " none ends on safe walkable floor (" +
             list_reasons({{r.out_nowhere, "lead off the floor or through a closed side"},
                           {r.out_forbidden, "end on forbidden cells"},
                           {r.out_unsafe, "end at dead ends"}}) +
             ")";
    r.problem = why;
    r.advice = "make the cells around the prop walkable (not forbidden or empty), or move the prop onto open floor";
    return;
  }
  r.problem = who + " will never be used: its use probability is 0";
  r.advice = "set a use probability above 0";
}

}  // namespace

PropReach prop_reach(const World& w, int instance) {
  require(instance >= 0 && instance < w.prop_count(),
          "prop_reach: no prop " + std::to_string(instance) + " (the layout has " + std::to_string(w.prop_count()) + ")");
  const int slot = w.active_slot(instance);
  const PropSlot& sl = w.slot(slot);
  PropReach r;
  for (size_t i = 0; i < sl.links.bridges.size(); ++i) {
    const Bridge& b = sl.links.bridges[i];
    if (b.into_patch) count_in(w, slot, b, r);
    else count_out(w, slot, static_cast<int>(i), b, r);
  }
  const PropInstance& inst = w.layout().props[static_cast<size_t>(instance)];
  r.use_probability_zero = !(inst.use_probability > 0);
  explain(inst, r);
  return r;
}

}  // namespace mp
