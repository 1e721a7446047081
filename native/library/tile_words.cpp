#include "library/tile_words.h"

#include <vector>

namespace mp {

namespace {

bool is_open(int mask, int side) { return (mask >> side) & 1; }

// The turn from entering through side `from` to leaving through side `to`
// (sides counter-clockwise: one step on is a right turn).
const char* turn_word(int from, int to) {
  switch (((to - from) % 4 + 4) % 4) {
    case 0: return "a U-turn";
    case 1: return "a right turn";
    case 2: return "straight on";
    default: return "a left turn";
  }
}

std::string join(const std::vector<std::string>& words, const char* last) {
  std::string s;
  for (size_t i = 0; i < words.size(); ++i) {
    if (i > 0) s += i + 1 == words.size() ? std::string(" ") + last + " " : ", ";
    s += words[i];
  }
  return s;
}

}  // namespace

const char* side_word(Side s) {
  switch (s) {
    case Side::South: return "south";
    case Side::East: return "east";
    case Side::North: return "north";
    case Side::West: return "west";
    default: return "prop face";
  }
}

std::string sides_words(int mask) {
  std::vector<std::string> names;
  for (int s = 0; s < 4; ++s)
    if (is_open(mask, s)) names.push_back(side_word(static_cast<Side>(s)));
  if (names.empty()) return "no side";
  return "the " + join(names, "and") + (names.size() == 1 ? " side" : " sides");
}

std::string kind_words(int mask) {
  mask &= 15;
  int open = 0;
  for (int s = 0; s < 4; ++s) open += is_open(mask, s);
  auto side = [](int s) { return std::string(side_word(static_cast<Side>(s % 4))); };
  switch (open) {
    case 0: return "closed (no side open)";
    case 4: return "omni (all four sides open)";
    case 3:
      for (int s = 0; s < 4; ++s)
        if (!is_open(mask, s)) return "T without " + side(s);
      break;
    case 1:
      for (int s = 0; s < 4; ++s)
        if (is_open(mask, s)) return "dead end open to the " + side(s);
      break;
    default:
      if (mask == 5) return "straight south-north";
      if (mask == 10) return "straight east-west";
      for (int s = 0; s < 4; ++s)
        if (is_open(mask, s) && is_open(mask, s + 1 == 4 ? 0 : s + 1)) return "corner " + side(s) + "-" + side(s + 1);
  }
  return "open to " + sides_words(mask);
}

std::string missing_ways(const Patch& tile, int mask) {
  std::vector<char> ok(tile.entries.size(), 0);
  for (const Connection& c : tile.connections) {
    if (c.entry < 0 || c.exit < 0 || static_cast<size_t>(c.entry) >= tile.entries.size() ||
        static_cast<size_t>(c.exit) >= tile.exits.size())
      continue;
    const int in = static_cast<int>(tile.entries[static_cast<size_t>(c.entry)].side);
    const int out = static_cast<int>(tile.exits[static_cast<size_t>(c.exit)].side);
    if (in < 4 && out < 4 && is_open(mask, in) && is_open(mask, out)) ok[static_cast<size_t>(c.entry)] = 1;
  }
  std::vector<std::string> parts;
  int on_open = 0;
  for (int s = 0; s < 4; ++s) {
    if (!is_open(mask, s)) continue;
    int total = 0, stuck = 0;
    for (size_t e = 0; e < tile.entries.size(); ++e) {
      if (static_cast<int>(tile.entries[e].side) != s) continue;
      ++total;
      stuck += !ok[e];
    }
    on_open += total;
    if (stuck == 0) continue;
    std::vector<std::string> ways;
    for (int t = 0; t < 4; ++t)
      if (is_open(mask, t)) ways.push_back(std::string(turn_word(s, t)) + " to the " + side_word(static_cast<Side>(t)));
    parts.push_back(std::to_string(stuck) + " of its " + std::to_string(total) + " entries from the " +
                    side_word(static_cast<Side>(s)) + " have no way out (" + join(ways, "or") + ")");
  }
  if (on_open == 0) return "it has no entries on " + sides_words(mask);
  return join(parts, "and");
}

}  // namespace mp
