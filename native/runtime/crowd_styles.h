#pragma once
// Walking styles as variation: one library holds several floor tiles of one
// motion type (a "walk" built from normal, masculine and feminine takes);
// each character of a Crowd keeps one style and plays, in every cell of that
// type, its style's tile. docs/runtime.md "Styles".
//
// The rule (no field in the file, so every library loads as before): floor
// tiles sharing a motion_type are the styles of that type; a tile's style is
// its name with the "<motion_type>-" prefix dropped ("walk-feminine" of type
// "walk" is style "feminine"), and a tile named exactly as its type is style
// "default" (every library made before styles).
#include <cstdint>
#include <string>
#include <vector>

#include "library/layout.h"
#include "library/patch.h"
#include "library/prop_links.h"
#include "runtime/world.h"

namespace mp {

struct StyleWeight {
  std::string style;
  double weight = 1;  // [>= 0] relative share of the characters
};

// Style of floor tile p (see above); "" for a patch that is not a floor tile.
std::string tile_style(const Patch& p);
// Every style of the library's floor tiles, in the order first met.
std::vector<std::string> library_styles(const Library& lib);

// The layout a character of `style` walks: every cell whose tile has a
// sibling of that style (same motion type) plays the sibling instead; cells
// of a type with no tile of that style keep their tile. A transition cell
// ("A>B@side") plays the transition between the style's tiles for A and B
// (its portals must meet the style's cells). Throws mp::Error when a
// sibling's size differs from the tile it replaces (one cell size), or when
// the style changes a tile a transition joins and the library has no
// transition between the style's tiles (naming the cell and the
// build-transition to run).
Layout style_layout(const Library& lib, const Layout& layout, const std::string& style);

// The links of prop `inst` for the world of a style whose tiles differ from
// the layout's: `connect` run on that style's layout (so the blocked tile
// connections are its own tiles' that pass through the prop) with the
// bridges dropped. The style's characters walk round the prop and never into
// it: a bridge is played in the base world's slots, which hold the layout
// tiles' bridges only (docs/runtime.md "Styles and props").
PropLinks obstacle_links(const Library& lib, const Layout& style_layout, const PropInstance& inst,
                         const PropConnector& connect);

// Checks the weights (known style, finite, >= 0, not all zero, each style
// once; errors name the key) and draws each of `characters` one style index
// into `weights`, deterministic per seed and independent of every other
// random stream of the crowd.
std::vector<std::uint8_t> assign_styles(const Library& lib, const std::vector<StyleWeight>& weights, int characters,
                                        std::uint64_t seed);

}  // namespace mp
