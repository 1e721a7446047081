#pragma once
// What each source take gave the tile, and which ways the entries could go
// before pruning: the counts behind build-tile's per-source table, its
// warnings ("this take contributes nothing") and its explanation of an
// empty tile ("no entry turns left"). Counted here, worded in Python
// (motionpatch.tiles); both land in Library::build_info ("sources", "turns").
#include <cstdint>
#include <string>
#include <vector>

#include "motion/database.h"
#include "similarity/similarity.h"
#include "tiles/connection_search.h"
#include "tiles/connection_table.h"
#include "tiles/portals.h"

namespace mp {

struct SourceUsage {
  std::string source;                 // Take::source
  int frames = 0;                     // frames of the take (at the tile rate)
  int crossings = 0;                  // grid-line crossings of its pelvis path (all grid offsets, no copies)
  int entries = 0;                    // entries from its crossings, symmetric copies included
  int entries_connected = 0;          // of those, entries with a connection before pruning
  int entries_kept = 0;               // entries that survived pruning
  std::int64_t connections_kept = 0;  // surviving connections that play at least one of its frames
  int frames_played = 0;              // distinct frames of it that surviving connections play
  int frames_searched = 0;            // frames whose similarity list was computed (the rows the search reads)
  int frames_similar_elsewhere = 0;   // of those, frames with a similar frame in another take
};

// Relative turn of a connection from the side it enters to the side it
// leaves: (exit side - entry side) mod 4 with sides counter-clockwise.
enum class Turn : int { Back = 0, Right = 1, Straight = 2, Left = 3 };
Turn turn_between(Side entry, Side exit);

// Before pruning: how many entries had at least one connection making each
// turn, and how many had all four (the omni rule keeps only those).
struct TurnCoverage {
  int entries = 0;
  int with_turn[4] = {0, 0, 0, 0};  // indexed by Turn
  int with_all = 0;
};

struct BuildOutcome {
  const std::vector<char>* entry_alive = nullptr;       // per entry (pair), after pruning
  const std::vector<char>* connection_alive = nullptr;  // per found connection, after pruning
};

std::vector<SourceUsage> count_source_usage(const Database& db, const SimilarityIndex& similar,
                                            const PortalSet& portals, const ConnectionTable& found,
                                            const BuildOutcome& outcome);

TurnCoverage count_turns(const PortalSet& portals, const ConnectionTable& found);
TurnCoverage count_turns(const PortalSet& portals, const std::vector<FoundConnection>& found);

// JSON for Library::build_info: an array of per-source objects, and an object.
std::string source_usage_json(const std::vector<SourceUsage>& usage);
std::string turn_coverage_json(const TurnCoverage& turns);

}  // namespace mp
