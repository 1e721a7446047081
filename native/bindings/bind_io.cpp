// The unit / up-axis / position-rule guesser (io/unit_guess.h). Guesses are
// plain dicts, so `motionpatch info --json` and build reports can print them.
#include <pybind11/stl.h>

#include "bindings/registry.h"
#include "common/error.h"
#include "io/bvh_texts.h"
#include "io/unit_guess.h"

namespace py = pybind11;

namespace {

py::dict guess_dict(const mp::UnitGuess& g) {
  py::list measures;
  for (const mp::UnitMeasure& m : g.measures) {
    py::dict d;
    d["measure"] = m.name;
    d["file_units"] = m.file_units;
    d["reference"] = m.reference;
    d["metres_per_unit"] = m.metres_per_unit;
    d["weight"] = m.weight;
    d["note"] = m.note;
    measures.append(d);
  }
  py::dict d;
  d["source"] = g.source;
  d["scale"] = g.scale;
  d["estimate"] = g.estimate;
  d["unit"] = g.unit;
  d["up"] = std::string(g.up_sign > 0 ? "+" : "-") + "XYZ"[g.up_axis];
  d["position_mode"] = g.position_mode == mp::PositionMode::Add ? "add" : "replace";
  d["position_note"] = g.position_note;
  d["body_height_m"] = g.body_height_m;
  d["evidence"] = measures;
  d["description"] = g.describe();
  return d;
}

mp::UnitOptions unit_options(double scale, const std::string& mode) {
  mp::UnitOptions o;
  o.scale = scale;
  o.guess_position_mode = mode == "auto";
  if (mode == "add") {
    o.position_mode = mp::PositionMode::Add;
  } else if (mode != "replace" && mode != "auto") {
    throw mp::Error("position_mode must be 'auto', 'replace' or 'add', not '" + mode + "'");
  }
  return o;
}

py::list unit_reads_list(std::vector<mp::UnitRead>& reads) {
  py::list out;
  for (mp::UnitRead& r : reads) out.append(py::make_tuple(std::move(r.db), guess_dict(r.guess)));
  return out;
}

std::vector<mp::BvhText> bvh_texts(const std::vector<std::pair<std::string, std::string>>& pairs) {
  std::vector<mp::BvhText> texts;
  texts.reserve(pairs.size());
  for (const auto& [source, text] : pairs) texts.push_back({source, text});
  return texts;
}

// Takes already in memory (e.g. decompressed .bvh.gz): the file readers' rules.
void bind_bvh_texts(py::module_& m) {
  m.def("read_bvh_unit_texts", [](const std::vector<std::pair<std::string, std::string>>& pairs, double scale,
                                  const std::string& mode) {
    const mp::UnitOptions o = unit_options(scale, mode);
    const std::vector<mp::BvhText> texts = bvh_texts(pairs);
    std::vector<mp::UnitRead> reads;
    {
      py::gil_scoped_release release;
      reads = mp::read_bvh_unit_texts(texts, o);
    }
    return unit_reads_list(reads);
  }, py::arg("texts"), py::arg("scale") = 0.0, py::arg("position_mode") = "auto",
     "read_bvh_units for [(source, BVH text)] pairs: the same rules, the texts parsed in parallel.");

  m.def("load_bvh_texts", [](const std::vector<std::pair<std::string, std::string>>& pairs, double scale,
                             const std::string& mode, double target_fps) {
    mp::LoadOptions o;
    o.bvh.scale = scale;
    if (mode == "add") {
      o.bvh.position_mode = mp::PositionMode::Add;
    } else if (mode != "replace") {
      throw mp::Error("position_mode must be 'replace' or 'add', not '" + mode + "'");
    }
    o.target_fps = target_fps;
    const std::vector<mp::BvhText> texts = bvh_texts(pairs);
    py::gil_scoped_release release;
    return mp::load_bvh_texts(texts, o);
  }, py::arg("texts"), py::arg("scale") = 1.0, py::arg("position_mode") = "replace", py::arg("target_fps") = 0.0,
     "load_bvh_files for [(source, BVH text)] pairs: parsed, resampled, joined in order.");
}

}  // namespace

MP_BINDINGS_ORDERED(io, 11) {
  m.def("guess_units", [](const mp::Database& raw) { return guess_dict(mp::guess_units(raw)); }, py::arg("raw"),
        "Units, up axis and position rule of a take read with position_mode='replace' and scale 1 (a dict with "
        "scale [m per file unit], unit, up, position_mode and the evidence).");

  m.def("read_bvh_units", [](const std::vector<std::string>& paths, double scale, const std::string& mode) {
    const mp::UnitOptions o = unit_options(scale, mode);
    std::vector<mp::UnitRead> reads;
    {
      py::gil_scoped_release release;
      reads = mp::read_bvh_units(paths, o);
    }
    return unit_reads_list(reads);
  }, py::arg("paths"), py::arg("scale") = 0.0, py::arg("position_mode") = "auto",
     "[(Database in metres, +Y up, guess dict)] per file; scale <= 0 guesses it, position_mode 'auto' guesses "
     "the rule. Files of one skeleton share one scale.");
  bind_bvh_texts(m);
}
