#include "io/bvh_texts.h"

namespace mp {
namespace {

std::vector<std::string> sources(const std::vector<BvhText>& texts) {
  std::vector<std::string> out;
  out.reserve(texts.size());
  for (const BvhText& t : texts) out.push_back(t.source);
  return out;
}

}  // namespace

Database load_bvh_texts(const std::vector<BvhText>& texts, const LoadOptions& options) {
  return load_bvh_takes(sources(texts), options, [&](size_t i, const BvhOptions& per_file) {
    return parse_bvh(texts[i].text, texts[i].source, per_file);
  });
}

std::vector<UnitRead> read_bvh_unit_texts(const std::vector<BvhText>& texts, const UnitOptions& options) {
  return read_bvh_units(sources(texts), options, [&](size_t i, const BvhOptions& per_file) {
    return parse_bvh(texts[i].text, texts[i].source, per_file);
  });
}

}  // namespace mp
