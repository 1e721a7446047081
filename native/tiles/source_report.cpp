#include "tiles/source_report.h"

#include <algorithm>

#include "common/error.h"
#include "tiles/json_text.h"

namespace mp {

namespace {

std::vector<int> take_of_frames(const Database& db) {
  std::vector<int> take(static_cast<size_t>(db.frame_count()), -1);
  for (size_t t = 0; t < db.takes.size(); ++t) {
    const Take& k = db.takes[t];
    for (int f = k.first_frame; f < k.first_frame + k.frame_count && f < db.frame_count(); ++f)
      take[static_cast<size_t>(f)] = static_cast<int>(t);
  }
  return take;
}

int take_at(const std::vector<int>& take, int frame) {
  return frame >= 0 && static_cast<size_t>(frame) < take.size() ? take[static_cast<size_t>(frame)] : -1;
}

// Entry counts per take: found, with a connection, kept.
void count_entries(const std::vector<int>& take, const PortalSet& portals, const ConnectionTable& found,
                   const std::vector<char>& entry_alive, std::vector<SourceUsage>& usage) {
  std::vector<char> connected(portals.entries.size(), 0);
  for (const int e : found.entries()) connected[static_cast<size_t>(e)] = 1;
  for (size_t e = 0; e < portals.entries.size(); ++e) {
    const int t = take_at(take, portals.entries[e].frame);
    if (t < 0) continue;
    SourceUsage& u = usage[static_cast<size_t>(t)];
    ++u.entries;
    if (static_cast<int>(e) < portals.base_count) ++u.crossings;
    if (connected[e]) ++u.entries_connected;
    if (entry_alive[e]) ++u.entries_kept;
  }
}

// Distinct frames per take played by the surviving connections, and the
// connections touching each take.
void count_played(const std::vector<int>& take, const ConnectionTable& found,
                  const std::vector<char>& connection_alive, std::vector<SourceUsage>& usage) {
  std::vector<char> played(take.size(), 0);
  std::vector<int> last_connection(usage.size(), -1);
  for (size_t c = 0; c < found.size(); ++c) {
    if (!connection_alive[c]) continue;
    for (const PlacedRun& r : found.runs(c))
      for (int f = r.first; f < r.first + r.count; ++f) {
        const int t = take_at(take, f);
        if (t < 0) continue;
        played[static_cast<size_t>(f)] = 1;
        if (last_connection[static_cast<size_t>(t)] != static_cast<int>(c)) {
          last_connection[static_cast<size_t>(t)] = static_cast<int>(c);
          ++usage[static_cast<size_t>(t)].connections_kept;
        }
      }
  }
  for (size_t f = 0; f < take.size(); ++f)
    if (played[f] && take[f] >= 0) ++usage[static_cast<size_t>(take[f])].frames_played;
}

}  // namespace

Turn turn_between(Side entry, Side exit) {
  return static_cast<Turn>(((static_cast<int>(exit) - static_cast<int>(entry)) % 4 + 4) % 4);
}

std::vector<SourceUsage> count_source_usage(const Database& db, const SimilarityIndex& similar,
                                            const PortalSet& portals, const ConnectionTable& found,
                                            const BuildOutcome& outcome) {
  require(outcome.entry_alive && outcome.entry_alive->size() == portals.entries.size(),
          "source usage: pruning result does not match the entries");
  require(outcome.connection_alive && outcome.connection_alive->size() == found.size(),
          "source usage: pruning result does not match the connections");
  require(similar.frame_count() == db.frame_count(), "source usage: similarity index does not match the database");
  const std::vector<int> take = take_of_frames(db);
  std::vector<SourceUsage> usage(db.takes.size());
  for (size_t t = 0; t < db.takes.size(); ++t) {
    usage[t].source = db.takes[t].source;
    usage[t].frames = db.takes[t].frame_count;
  }
  count_entries(take, portals, found, *outcome.entry_alive, usage);
  count_played(take, found, *outcome.connection_alive, usage);
  for (int f = 0; f < db.frame_count(); ++f) {
    const int t = take[static_cast<size_t>(f)];
    if (t < 0 || !similar.row_listed(f)) continue;
    ++usage[static_cast<size_t>(t)].frames_searched;
    const std::int32_t* n = similar.neighbours_of(f);
    const int k = similar.neighbour_count(f);
    if (std::any_of(n, n + k, [&](std::int32_t g) { return take_at(take, g) != t; }))
      ++usage[static_cast<size_t>(t)].frames_similar_elsewhere;
  }
  return usage;
}

TurnCoverage count_turns(const PortalSet& portals, const std::vector<FoundConnection>& found) {
  return count_turns(portals, ConnectionTable(found, 1, static_cast<int>(portals.entries.size()), 0));
}

TurnCoverage count_turns(const PortalSet& portals, const ConnectionTable& found) {
  TurnCoverage cov;
  cov.entries = static_cast<int>(portals.entries.size());
  std::vector<std::uint8_t> ways(portals.entries.size(), 0);
  for (size_t c = 0; c < found.size(); ++c) {
    const size_t e = static_cast<size_t>(found.entry(c));
    const Turn t = turn_between(portals.entries[e].side, portals.exits[static_cast<size_t>(found.exit(c))].side);
    ways[e] = static_cast<std::uint8_t>(ways[e] | (1u << static_cast<int>(t)));
  }
  for (std::uint8_t w : ways) {
    for (int t = 0; t < 4; ++t)
      if ((w >> t) & 1) ++cov.with_turn[t];
    if (w == 15) ++cov.with_all;
  }
  return cov;
}

std::string source_usage_json(const std::vector<SourceUsage>& usage) {
  std::string s = "[";
  for (size_t i = 0; i < usage.size(); ++i) {
    const SourceUsage& u = usage[i];
    JsonObject o;
    o.add("source", u.source)
        .add("frames", u.frames)
        .add("crossings", u.crossings)
        .add("entries", u.entries)
        .add("entries_connected", u.entries_connected)
        .add("entries_kept", u.entries_kept)
        .add("connections_kept", static_cast<long long>(u.connections_kept))
        .add("frames_played", u.frames_played)
        .add("frames_searched", u.frames_searched)
        .add("frames_similar_elsewhere", u.frames_similar_elsewhere);
    s += (i ? ", " : "") + o.str();
  }
  return s + "]";
}

std::string turn_coverage_json(const TurnCoverage& turns) {
  JsonObject o;
  o.add("entries", turns.entries)
      .add("straight", turns.with_turn[static_cast<int>(Turn::Straight)])
      .add("left", turns.with_turn[static_cast<int>(Turn::Left)])
      .add("right", turns.with_turn[static_cast<int>(Turn::Right)])
      .add("back", turns.with_turn[static_cast<int>(Turn::Back)])
      .add("all_four", turns.with_all);
  return o.str();
}

}  // namespace mp
