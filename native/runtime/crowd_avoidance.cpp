#include "runtime/crowd_avoidance.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mp {

namespace {

// Ground position of a connection played from `start`, at frame f. Past its
// end it is extrapolated along the last sample velocity.
struct Track {
  SampleSpan sp;
  std::int64_t start;
  // Hot (every avoidance check, every few frames): kept small so it inlines.
  inline void at(std::int64_t f, double& x, double& y) const {
    const std::int64_t i = f - start;
    if (i < sp.count) {
      const RootSample& s = sp.samples[i];
      if (sp.rot == 0.f) {  // tile connections and bridges: a shift only
        x = sp.ox + s.x;
        y = sp.oy + s.y;
      } else {
        sp.world(s, x, y);
      }
      return;
    }
    beyond(i, x, y);
  }
  void beyond(std::int64_t i, double& x, double& y) const {
    const std::int64_t n = sp.count;
    double ax, ay, bx, by;
    sp.world(sp.samples[n - 1], ax, ay);
    sp.world(sp.samples[n >= 2 ? n - 2 : n - 1], bx, by);
    const double k = static_cast<double>(i - n + 1);
    x = ax + (ax - bx) * k;
    y = ay + (ay - by) * k;
  }
};

}  // namespace

Avoidance::Avoidance(int characters, int cells, double radius, int stride, int horizon, const Library* lib)
    : radius_(radius), stride_(stride), horizon_(horizon), chars_(static_cast<size_t>(characters)),
      cell_chars_(static_cast<size_t>(cells)) {
  if (!lib) return;
  tile_box_.resize(lib->patches.size());
  for (size_t p = 0; p < lib->patches.size(); ++p) {
    const Patch& patch = lib->patches[p];
    if (!is_floor_patch(patch.kind)) continue;
    std::vector<float>& boxes = tile_box_[p];
    boxes.reserve(patch.connections.size() * 4);
    for (const Connection& cn : patch.connections) {
      float b[4] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                    std::numeric_limits<float>::lowest(), std::numeric_limits<float>::lowest()};
      for (std::int32_t i = 0; i < cn.sample_count; ++i) {
        const RootSample& s = patch.samples[static_cast<size_t>(cn.first_sample + i)];
        b[0] = std::min(b[0], s.x);
        b[1] = std::min(b[1], s.y);
        b[2] = std::max(b[2], s.x);
        b[3] = std::max(b[3], s.y);
      }
      boxes.insert(boxes.end(), b, b + 4);
    }
  }
}

void Avoidance::refresh_spans(const World& w) {
  for (Placed& p : chars_)
    if (p.placed) p.span = w.span(p.seg.move);
}

void Avoidance::place(const World& w, int k, const CrowdSegment& s) {
  Placed& ch = chars_[static_cast<size_t>(k)];
  if (ch.placed) {
    auto& list = cell_chars_[static_cast<size_t>(ch.seg.move.cell)];
    list.erase(std::find_if(list.begin(), list.end(), [k](const CellEntry& e) { return e.k == k; }));
  }
  const bool was_prop = ch.placed && ch.seg.move.kind != SegKind::Tile, is_prop = s.move.kind != SegKind::Tile;
  if (was_prop != is_prop) {
    if (is_prop) prop_chars_.insert(std::lower_bound(prop_chars_.begin(), prop_chars_.end(), k), k);
    else prop_chars_.erase(std::lower_bound(prop_chars_.begin(), prop_chars_.end(), k));
  }
  ch.seg = s;
  ch.span = w.span(s.move);
  ch.placed = true;
  segment_box(w, s.move, ch.span, ch.box);
  cell_chars_[static_cast<size_t>(s.move.cell)].push_back({{ch.box[0], ch.box[1], ch.box[2], ch.box[3]}, k});
}

void Avoidance::segment_box(const World& w, const Move& m, const SampleSpan& sp, double* box) const {
  // Every ground point Track::at can return for this move: its samples and
  // the straight extrapolation avoid_horizon frames past its end.
  (void)w;
  box[0] = box[1] = std::numeric_limits<double>::max();
  box[2] = box[3] = std::numeric_limits<double>::lowest();
  auto add = [&](double x, double y) {
    box[0] = std::min(box[0], x);
    box[1] = std::min(box[1], y);
    box[2] = std::max(box[2], x);
    box[3] = std::max(box[3], y);
  };
  double x = 0, y = 0;
  if (m.kind == SegKind::Tile && sp.count > 0 && static_cast<size_t>(m.patch) < tile_box_.size() &&
      !tile_box_[static_cast<size_t>(m.patch)].empty()) {
    // A tile move is a shift (rot 0): rounding is monotonic, so the shifted
    // tabled extremes are the extremes of the shifted samples, bit for bit.
    const float* lb = &tile_box_[static_cast<size_t>(m.patch)][static_cast<size_t>(m.conn) * 4];
    add(sp.ox + lb[0], sp.oy + lb[1]);
    add(sp.ox + lb[2], sp.oy + lb[3]);
    sp.world(sp.samples[sp.count - 1], x, y);
  } else {
    for (std::int32_t i = 0; i < sp.count; ++i) {
      sp.world(sp.samples[i], x, y);
      add(x, y);
    }
  }
  if (sp.count > 0) {
    double px, py;
    sp.world(sp.samples[sp.count >= 2 ? sp.count - 2 : 0], px, py);
    const double h = static_cast<double>(horizon_);
    add(x + (x - px) * h, y + (y - py) * h);
  }
  // float samples placed in double: a hair of slack so the box test never cuts a pair Track would see
  box[0] -= 1e-4;
  box[1] -= 1e-4;
  box[2] += 1e-4;
  box[3] += 1e-4;
}

void Avoidance::cells_near(const World& w, int home, double x0, double y0, double x1, double y1, int& i0, int& j0,
                           int& i1, int& j1) const {
  const Layout& L = w.layout();
  const double cs = w.cell_size();
  auto cell_i = [&](double x) {
    const double f = std::floor((x - L.origin_x) / cs);
    return static_cast<int>(std::max(-1.0, std::min(f, static_cast<double>(L.width))));
  };
  auto cell_j = [&](double y) {
    const double f = std::floor((y - L.origin_y) / cs);
    return static_cast<int>(std::max(-1.0, std::min(f, static_cast<double>(L.height))));
  };
  const int ci = home % L.width, cj = home / L.width;
  i0 = std::max(0, std::min(ci, cell_i(x0)) - 1);
  i1 = std::min(L.width - 1, std::max(ci, cell_i(x1)) + 1);
  j0 = std::max(0, std::min(cj, cell_j(y0)) - 1);
  j1 = std::min(L.height - 1, std::max(cj, cell_j(y1)) + 1);
}

bool Avoidance::someone_within(const World& w, int k, int cell, double x, double y, std::int64_t t, double reach) const {
  if (!(reach > 0)) return false;
  int i0, j0, i1, j1;
  cells_near(w, cell, x - reach, y - reach, x + reach, y + reach, i0, j0, i1, j1);
  auto near = [&](std::int32_t o) {
    if (o == k) return false;
    const Placed& oc = chars_[static_cast<size_t>(o)];
    // Frame t is the first one conflicts() compares for a move played from t
    // on (its frames start at max(t, the other's start), end H frames past
    // the other's end).
    if (!oc.placed || t < oc.seg.start || t >= oc.seg.start + oc.span.count + horizon_) return false;
    double ox, oy;
    Track{oc.span, oc.seg.start}.at(t, ox, oy);
    return (ox - x) * (ox - x) + (oy - y) * (oy - y) < reach * reach;
  };
  const Layout& L = w.layout();
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i)
      for (const CellEntry& e : cell_chars_[static_cast<size_t>(L.index(i, j))])
        if (near(e.k)) return true;
  for (std::int32_t o : prop_chars_)
    if (near(o)) return true;
  return false;
}

bool Avoidance::conflicts(const World& w, int k, const Move& m, std::int64_t t, double* min_d, bool committed_only,
                          std::int64_t from, double give_up, CellRect* read) const {
  const double r = radius_, r2 = r * r;
  const Track mine{w.span(m), t};
  const std::int64_t n_mine = mine.sp.count;
  const Layout& L = w.layout();
  const std::int64_t H = committed_only ? 0 : horizon_;
  double best = 1e18;
  const int stride = stride_;
  double mb[4];
  segment_box(w, m, mine.sp, mb);
  // Others are listed in the cell of their segment (a tile connection stays
  // in its cell, its extrapolation spills into the next): look at the cells
  // under this move's box grown by the radius, and one ring more. Bridges
  // and prop patches can reach further than one cell from the cell they are
  // listed in: those (few) characters are checked wherever they are listed.
  int i0, j0, i1, j1;
  cells_near(w, m.cell, mb[0] - r, mb[1] - r, mb[2] + r, mb[3] + r, i0, j0, i1, j1);
  // The box test below rejects an entry apart from mb grown by r, computed
  // as here: an entry apart from the union of these is apart from each.
  if (read) read->add(i0, j0, i1, j1, mb[0] - r, mb[1] - r, mb[2] + r, mb[3] + r);
  auto apart = [&](const double* box) {
    return box[0] > mb[2] + r || box[2] < mb[0] - r || box[1] > mb[3] + r || box[3] < mb[1] - r;
  };
  // true: within the radius and the caller only wants to know that, or
  // (give_up) no farther than give_up: the search can stop; boxed: the box
  // test was done on the cell's copy. The minimum only falls as pairs are
  // looked at and sqrt is monotonic, so a move cut off at give_up could not
  // have ended farther than it.
  auto check = [&](std::int32_t o, bool boxed) {
    if (o == k) return false;
    const Placed& oc = chars_[static_cast<size_t>(o)];
    if (!boxed && apart(oc.box)) return false;
    const CrowdSegment& os = oc.seg;
    const Track other{oc.span, os.start};
    const std::int64_t n_other = other.sp.count;
    // Both committed (plus the extrapolated horizon past either end).
    const std::int64_t lo = std::max(std::max(t, from), os.start);
    const std::int64_t hi = std::min(t + n_mine + H, os.start + n_other + H);
    for (std::int64_t f = lo; f < hi; f += stride) {
      if (f >= t + n_mine && f >= os.start + n_other) break;  // both extrapolated: unknown
      double ax, ay, bx, by;
      mine.at(f, ax, ay);
      other.at(f, bx, by);
      const double d2 = (ax - bx) * (ax - bx) + (ay - by) * (ay - by);
      if (d2 < best) {
        best = d2;
        if (d2 < r2 && (!min_d || std::sqrt(d2) <= give_up)) return true;
      }
    }
    return false;
  };
  auto look = [&] {
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i)
        for (const CellEntry& e : cell_chars_[static_cast<size_t>(L.index(i, j))])
          if (!apart(e.box) && check(e.k, true)) return;
    for (std::int32_t o : prop_chars_) {
      const int oc = chars_[static_cast<size_t>(o)].seg.move.cell;
      const int oi = oc % L.width, oj = oc / L.width;
      if (oi >= i0 && oi <= i1 && oj >= j0 && oj <= j1) continue;  // seen above
      if (check(o, false)) return;
    }
  };
  look();
  if (min_d) *min_d = std::sqrt(best);
  return best < r2;
}

}  // namespace mp
