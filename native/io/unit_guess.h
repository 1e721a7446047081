#pragma once
// The one guesser of a BVH take's units, up axis and position-channel rule,
// from human proportions (docs/conventions.md, "Guessing units"). Every path
// that loads mocap without an explicit scale (CLI, Python API, add-on) asks
// this, so they all agree and can show the same evidence.
#include <optional>
#include <string>
#include <vector>

#include "io/bvh_files.h"
#include "motion/database.h"

namespace mp {

// One human measure taken from the take, in the file's own units.
struct UnitMeasure {
  std::string name;            // "leg length", "pelvis height", "walking speed"
  double file_units = 0.0;     // measured value [file units, or file units/s for speed]
  double reference = 0.0;      // typical adult value [m, or m/s]
  double metres_per_unit = 0.0;  // reference / file_units: the scale this measure implies
  double weight = 0.0;         // weight in the combined estimate (0: not used, see note)
  std::string note;            // how it was measured, or why it was not used
};

struct UnitGuess {
  std::string source;          // the take's file
  double scale = 1.0;          // metres per file unit to use
  double estimate = 1.0;       // the combined estimate before snapping [m per unit]
  std::string unit;            // standard unit snapped to ("cm", "inch", ...), or "" (continuous)
  int up_axis = 1;             // file axis (0 X, 1 Y, 2 Z) pointing up
  int up_sign = 1;             // +1 or -1
  PositionMode position_mode = PositionMode::Replace;
  std::string position_note;   // why this rule
  double body_height_m = 0.0;  // highest joint over the floor at `scale` (75th percentile of frames)
  std::vector<UnitMeasure> measures;

  // "0.0564 m per unit (CMU ASF unit) from leg length 14.6 -> 0.0573, ..."
  std::string describe() const;
};

// Guess from a take read with PositionMode::Replace and scale 1 (the file's
// own numbers). Throws mp::Error naming the file when the skeleton has no
// legs or its proportions are implausible for a human (the measures disagree
// by more than a factor 1.6, or the body would be under 0.3 m or over 4 m
// tall), saying to pass an explicit scale. `rule`: the position rule when it
// is known (then not guessed).
UnitGuess guess_units(const Database& raw, std::optional<PositionMode> rule = std::nullopt);

// Switch a database read with PositionMode::Replace to PositionMode::Add
// (position channels added to OFFSET) in place; no-op for Replace.
void set_position_mode(Database& raw, PositionMode mode);

// Turn the file's up axis into +Y (the BVH convention every later room
// assumes) by rotating the root's translation, rotation and OFFSET; no-op
// when it already is +Y.
void make_y_up(Database& db, int up_axis, int up_sign);

}  // namespace mp

namespace mp {

struct UnitOptions {
  double scale = 0.0;           // metres per file unit; <= 0: guessed (an explicit scale always wins)
  bool guess_position_mode = true;
  PositionMode position_mode = PositionMode::Replace;  // used when !guess_position_mode
};

struct UnitRead {
  Database db;      // in metres (or the given scale), +Y up, with the chosen position rule
  UnitGuess guess;  // what was guessed (scale = the one used; unit "given" for an explicit scale)
};

// Read BVH files (in parallel) and bring each to metres, +Y up and the right
// position rule. Files of one skeleton (same joints and OFFSETs) share one
// scale: the median of their guesses, so one actor never gets two sizes.
// With an explicit scale and position rule nothing is guessed; with an
// explicit scale only, a skeleton the guesser cannot read keeps Y up and
// Blender's rule. Throws mp::Error naming the first bad file.
std::vector<UnitRead> read_bvh_units(const std::vector<std::string>& paths, const UnitOptions& options);

// read_bvh_units with take i read by read(i, ...) (a file, or a text in
// memory: io/bvh_texts.h); `names` (one per take) only size the list. The
// one place the unit rules live.
std::vector<UnitRead> read_bvh_units(const std::vector<std::string>& names, const UnitOptions& options,
                                     const BvhTakeRead& read);

}  // namespace mp
