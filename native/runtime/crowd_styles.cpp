// Styles of one motion type (crowd_styles.h): which tile a style plays in a
// cell, and which style each character keeps.
#include "runtime/crowd_styles.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <utility>

#include "common/error.h"
#include "runtime/random.h"

namespace mp {

namespace {
constexpr std::size_t kMaxStyles = 255;  // a style index is one byte per character

std::string known_styles(const Library& lib) {
  std::string out;
  for (const std::string& s : library_styles(lib)) out += (out.empty() ? "'" : ", '") + s + "'";
  return out.empty() ? "none (no floor tile)" : out;
}

// The tile of `style` with the motion type of tile `patch`, -1 for none.
int sibling(const Library& lib, int patch, const std::string& style) {
  const Patch& p = lib.patches[static_cast<size_t>(patch)];
  if (p.kind != PatchKind::Tile || tile_style(p) == style) return patch;
  for (size_t q = 0; q < lib.patches.size(); ++q) {
    const Patch& o = lib.patches[q];
    if (o.kind == PatchKind::Tile && o.motion_type == p.motion_type && tile_style(o) == style)
      return static_cast<int>(q);
  }
  return -1;
}

int patch_named(const Library& lib, const std::string& name, PatchKind kind) {
  for (size_t q = 0; q < lib.patches.size(); ++q)
    if (lib.patches[q].kind == kind && lib.patches[q].name == name) return static_cast<int>(q);
  return -1;
}

// The tiles transition `t` joins, read from its name "A>B@side" (the
// builder's naming, tiles/transition_tile.h); {-1, -1} when they are gone.
std::pair<int, int> transition_tiles(const Library& lib, const Patch& t) {
  const std::string pair = t.name.substr(0, t.name.rfind('@'));
  for (size_t a = 0; a < lib.patches.size(); ++a) {
    const std::string& an = lib.patches[a].name;
    if (lib.patches[a].kind != PatchKind::Tile || pair.compare(0, an.size() + 1, an + ">") != 0) continue;
    const int b = patch_named(lib, pair.substr(an.size() + 1), PatchKind::Tile);
    if (b >= 0) return {static_cast<int>(a), b};
  }
  return {-1, -1};
}

// The transition a character of `style` plays in cell c, which holds
// transition `patch`: the one between the style's tiles for the two it
// joins, on the same side ("walk>run@west" -> "walk-feminine>run@west", or
// built the other way round, "run>walk-feminine@east"); `patch` itself when
// the style plays neither. Its portals are those tiles' own, so it meets the
// style's cells; the transition of the layout's tiles would not.
int transition_sibling(const Library& lib, const Layout& layout, int c, int patch, const std::string& style) {
  static const char* const kSides[] = {"south", "east", "north", "west"};
  const Patch& t = lib.patches[static_cast<size_t>(patch)];
  const auto [a, b] = transition_tiles(lib, t);
  if (a < 0) return patch;
  const int sa = std::max(sibling(lib, a, style), a), sb = std::max(sibling(lib, b, style), b);
  if (sa == a && sb == b) return patch;
  const std::string side = t.name.substr(t.name.rfind('@') + 1);
  const auto at = std::find(std::begin(kSides), std::end(kSides), side);
  const std::string& na = lib.patches[static_cast<size_t>(sa)].name;
  const std::string& nb = lib.patches[static_cast<size_t>(sb)].name;
  int q = patch_named(lib, na + ">" + nb + "@" + side, PatchKind::Transition);
  if (q < 0 && at != std::end(kSides))
    q = patch_named(lib, nb + ">" + na + "@" + kSides[(at - std::begin(kSides) + 2) % 4], PatchKind::Transition);
  const Patch& ta = lib.patches[static_cast<size_t>(a)];
  const Patch& tb = lib.patches[static_cast<size_t>(b)];
  require(q >= 0, "style '" + style + "': layout cell (" + std::to_string(c % layout.width) + ", " +
                      std::to_string(c / layout.width) + ") holds transition '" + t.name + "' between tiles '" +
                      ta.name + "' and '" + tb.name + "', but style '" + style + "' plays '" + na + "' and '" + nb +
                      "' there and the library has no transition between those two; add it with "
                      "build-transition LIB " + na + " " + nb + " (or give style '" + style + "' no weight)");
  return q;
}
}  // namespace

std::string tile_style(const Patch& p) {
  if (p.kind != PatchKind::Tile) return "";
  const std::string prefix = p.motion_type + "-";
  if (p.name.size() > prefix.size() && p.name.compare(0, prefix.size(), prefix) == 0) return p.name.substr(prefix.size());
  return p.name == p.motion_type ? "default" : p.name;
}

std::vector<std::string> library_styles(const Library& lib) {
  std::vector<std::string> out;
  for (const Patch& p : lib.patches) {
    if (p.kind != PatchKind::Tile) continue;
    const std::string s = tile_style(p);
    if (std::find(out.begin(), out.end(), s) == out.end()) out.push_back(s);
  }
  return out;
}

Layout style_layout(const Library& lib, const Layout& layout, const std::string& style) {
  Layout out = layout;
  for (size_t k = 0; k < out.cells.size(); ++k) {
    Cell& c = out.cells[k];
    if (c.patch < 0 || static_cast<size_t>(c.patch) >= lib.patches.size()) continue;
    const int q = lib.patches[static_cast<size_t>(c.patch)].kind == PatchKind::Transition
                      ? transition_sibling(lib, layout, static_cast<int>(k), c.patch, style)
                      : sibling(lib, c.patch, style);
    if (q < 0 || q == c.patch) continue;
    const Patch& a = lib.patches[static_cast<size_t>(c.patch)];
    const Patch& b = lib.patches[static_cast<size_t>(q)];
    require(a.size_x == b.size_x && a.size_y == b.size_y,
            "style '" + style + "': tile '" + b.name + "' is " + std::to_string(b.size_x) + " m but '" + a.name +
                "' it stands in for is " + std::to_string(a.size_x) +
                " m; build every style of a motion type at one --size");
    c.patch = q;
  }
  return out;
}

PropLinks obstacle_links(const Library& lib, const Layout& style_layout, const PropInstance& inst,
                         const PropConnector& connect) {
  require(static_cast<bool>(connect), "prop '" + inst.name + "': a layout with props needs a prop connector");
  PropLinks links = connect(lib, style_layout, inst);
  links.bridges.clear();
  return links;
}

std::vector<std::uint8_t> assign_styles(const Library& lib, const std::vector<StyleWeight>& weights, int characters,
                                        std::uint64_t seed) {
  const std::vector<std::string> styles = library_styles(lib);
  require(weights.size() <= kMaxStyles, "style weights: at most " + std::to_string(kMaxStyles) + " styles");
  double total = 0;
  for (size_t i = 0; i < weights.size(); ++i) {
    const StyleWeight& w = weights[i];
    require(std::find(styles.begin(), styles.end(), w.style) != styles.end(),
            "style weights: unknown style '" + w.style + "'; the library's styles are " + known_styles(lib) +
                " (a tile 'TYPE-STYLE' of motion type TYPE is style STYLE)");
    require(std::isfinite(w.weight) && w.weight >= 0,
            "style weights: the weight of '" + w.style + "' must be a finite number >= 0, got " + std::to_string(w.weight));
    for (size_t j = 0; j < i; ++j)
      require(weights[j].style != w.style, "style weights: style '" + w.style + "' is given twice (once each)");
    total += w.weight;
  }
  require(weights.empty() || total > 0, "style weights: every weight is 0; give at least one style a weight above 0");
  std::vector<std::uint8_t> out(static_cast<size_t>(std::max(characters, 0)), 0);
  if (weights.size() <= 1) return out;
  // Its own stream (not the characters'), so giving weights changes nothing else.
  SplitMix64 rng = SplitMix64::stream(seed ^ 0x5354594C45ull /* "STYLE" */, 0);
  for (int k = 0; k < characters; ++k) {
    double u = rng.uniform() * total;
    size_t i = 0;
    while (i + 1 < weights.size() && (weights[i].weight == 0 || u >= weights[i].weight)) {
      u -= weights[i].weight;
      ++i;
    }
    while (weights[i].weight == 0) --i;  // rounding past the last style with a weight
    out[static_cast<size_t>(k)] = static_cast<std::uint8_t>(i);
  }
  return out;
}

}  // namespace mp
