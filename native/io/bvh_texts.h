#pragma once
// BVH takes whose text is already in memory (decompressed by the caller,
// e.g. from gzip): read with exactly the rules of the file readers.
#include <string>
#include <vector>

#include "io/bvh_files.h"
#include "io/unit_guess.h"

namespace mp {

struct BvhText {
  std::string source;  // the name errors and the take's source carry (the file it came from)
  std::string text;    // the whole BVH text
};

// load_bvh_files for texts: parsed (in parallel), resampled, joined in order.
Database load_bvh_texts(const std::vector<BvhText>& texts, const LoadOptions& options = {});

// read_bvh_units for texts: metres, +Y up, the position rule, one scale per skeleton.
std::vector<UnitRead> read_bvh_unit_texts(const std::vector<BvhText>& texts, const UnitOptions& options);

}  // namespace mp
