// Crowd::plan_frame: the decisions of one frame. In character order, each
// decision sees the segments committed before it in the same frame. On
// threads, with the same result (decide_on_threads):
//  1. every character due to decide chooses at once, from the frame's
//     state before any of this frame's commits (each writes only its own
//     Character and its log; its checks record the cells they read and the
//     box beyond which they reject entries by their boxes);
//  2. in character order, a proposal is taken if no commit before it in this
//     frame took out of or put into a cell it read an entry its checks could
//     have looked at (a box not apart from its box); else the character is
//     restored and chooses again, now after those commits, as it would have
//     in order. Then it commits, and its two list changes are noted.
// A decision depends on the shared state only through the list entries its
// avoidance checks look at (no props: prop characters are looked at wherever
// they are, and prop occupancy is shared); the entries it rejects by box do
// not change what it computes, and a list keeps its order when an entry
// leaves it (one joins at its end). So a proposal none of whose entries
// changed is the decision the character order makes, bit for bit, whatever
// the number of threads.
#include <algorithm>
#include <string>

#include "common/error.h"
#include "runtime/crowd.h"

namespace mp {

namespace {

// Fewer decisions than this in a frame are made in order: starting threads
// would cost more than they save.
constexpr std::size_t kDecidersOnThreads = 64;
// A frame where more than a third of the proposals had to be made again (a
// jam: every decision reads the cells its neighbours' commits change) costs
// more than in order; the next frames are then planned in order, and threads
// tried again after them. (Either way the result is the same.)
constexpr int kInOrderAfterRedone = 16;

}  // namespace

Crowd::Segment Crowd::decide(int k, std::int64_t t, DecisionLog& log) {
  const Character& ch = chars_[static_cast<size_t>(k)];
  const int s2 = world_of(k).destination(ch.seg.move);
  if (s2 < 0)
    fail("character " + std::to_string(k) + ": its " + seg_kind_name(ch.seg.move.kind) + " segment leads nowhere");
  return choose(k, s2, t, log);
}

void Crowd::commit_decision(int k, const Segment& next) {
  const World& w = world_of(k);
  const int s2 = w.destination(chars_[static_cast<size_t>(k)].seg.move);
  if (!w.is_prop_state(s2) && w.effective(w.state_cell(s2)) == CellType::Walkable &&
      next.move.kind == SegKind::Tile) {
    const int c3 = w.next_cell(next.move.cell, next.move.conn);
    if (c3 >= 0 && w.effective(c3) == CellType::Forbidden) ++stats_.forbidden_entries;
  }
  commit(k, next);
  ++stats_.junctions;  // the segment starts now (window statistics count every start inside a step)
  if (posing_ && (posed_.empty() || posed_[static_cast<size_t>(k)])) window_[static_cast<size_t>(k)].push_back(next);
}

Crowd::Segment Crowd::decide_counted(int k, std::int64_t t) {
  DecisionLog log;
  try {
    const Segment next = decide(k, t, log);
    add_to_stats(log);
    return next;
  } catch (...) {
    add_to_stats(log);  // a dead end counts before it is reported
    throw;
  }
}

void Crowd::decide_in_order(std::int64_t t) {
  for (std::int32_t k : plan_.deciders) commit_decision(k, decide_counted(k, t));
}

bool Crowd::can_decide_on_threads() const {
  // Props (occupancy, prop characters seen from anywhere) and turns inside
  // segments are planned in order.
  return params_.threads > 1 && plan_.deciders.size() >= kDecidersOnThreads && world_.prop_count() == 0 &&
         !turns_ && avoidance_.reads_only_its_cells();
}

bool Crowd::read_cells_changed(const CellRect& read) const {
  if (read.empty()) return false;
  const int W = world_.layout().width;
  for (int j = read.j0; j <= read.j1; ++j)
    for (int i = read.i0; i <= read.i1; ++i) {
      const size_t c = static_cast<size_t>(j) * W + i;
      if (plan_.cell_changed[c] != plan_.frame) continue;
      for (std::int32_t x = plan_.cell_first[c]; x >= 0; x = plan_.changes[static_cast<size_t>(x)].next)
        if (read.may_read(plan_.changes[static_cast<size_t>(x)].box)) return true;
    }
  return false;
}

void Crowd::note_change(int cell, const double* box) {
  if (cell < 0) return;
  FramePlan& p = plan_;
  const size_t c = static_cast<size_t>(cell);
  const std::int32_t head = p.cell_changed[c] == p.frame ? p.cell_first[c] : -1;
  p.cell_changed[c] = p.frame;
  p.cell_first[c] = static_cast<std::int32_t>(p.changes.size());
  p.changes.push_back({{box[0], box[1], box[2], box[3]}, head});
}

void Crowd::decide_on_threads(std::int64_t t) {
  FramePlan& p = plan_;
  const size_t D = p.deciders.size();
  p.proposal.resize(D);
  p.log.resize(D);
  p.before.resize(D);
  p.proposed.assign(D, 0);
  const size_t cells = static_cast<size_t>(world_.layout().width) * world_.layout().height;
  if (p.cell_changed.size() != cells) {
    p.cell_changed.assign(cells, -1);
    p.cell_first.assign(cells, -1);
  }
  p.changes.clear();
  for (size_t i = 0; i < D; ++i) p.before[i] = chars_[static_cast<size_t>(p.deciders[i])];
  // Phase 1: proposals from the state before this frame's commits. A
  // decision that throws is left to phase 2, which reports it in order.
  ThreadPool& threads = pool();
  parallel_chunks(threads, D, threads.threads(), [&](int, size_t i0, size_t i1) {
    for (size_t i = i0; i < i1; ++i) {
      p.log[i] = DecisionLog{};
      try {
        p.proposal[i] = decide(p.deciders[i], t, p.log[i]);
        p.proposed[i] = 1;
      } catch (...) {
        p.proposed[i] = 0;
      }
    }
  });
  // Phase 2: commits in character order.
  ++p.frame;
  size_t redone = 0;
  for (size_t i = 0; i < D; ++i) {
    const int k = p.deciders[i];
    Segment next = p.proposal[i];
    ++stats_.decisions_on_threads;
    if (p.proposed[i] && !read_cells_changed(p.log[i].read)) {
      add_to_stats(p.log[i]);
    } else {
      ++stats_.decisions_redone;
      ++redone;
      chars_[static_cast<size_t>(k)] = p.before[i];  // its random draws taken back
      next = decide_counted(k, t);
    }
    // A commit takes k's entry out of one cell's list and puts it in another.
    const int from_cell = avoidance_.cell_of(k);
    double from_box[4];
    std::copy(avoidance_.box_of(k), avoidance_.box_of(k) + 4, from_box);
    commit_decision(k, next);
    note_change(from_cell, from_box);
    note_change(avoidance_.cell_of(k), avoidance_.box_of(k));
  }
  if (3 * redone > D) p.in_order_frames = kInOrderAfterRedone;
}

void Crowd::plan_frame(std::int64_t t) {
  if (world_.has_pending_empty()) refresh_pending_empty();
  drop_vacated_slots();
  if (turns_) consider_turns(t);
  plan_.deciders.clear();
  for (int k = 0; k < characters(); ++k)
    if (t >= seg_end_[static_cast<size_t>(k)]) plan_.deciders.push_back(k);
  if (!can_decide_on_threads()) {
    decide_in_order(t);
  } else if (plan_.in_order_frames > 0) {
    --plan_.in_order_frames;
    decide_in_order(t);
  } else {
    decide_on_threads(t);
  }
  measure_distances(t);
}

std::size_t Crowd::FramePlan::held_bytes() const {
  return deciders.capacity() * sizeof(std::int32_t) + proposal.capacity() * sizeof(Segment) +
         log.capacity() * sizeof(DecisionLog) + before.capacity() * sizeof(Character) + proposed.capacity() +
         cell_changed.capacity() * sizeof(std::int64_t) + cell_first.capacity() * sizeof(std::int32_t) +
         changes.capacity() * sizeof(Change);
}

}  // namespace mp
