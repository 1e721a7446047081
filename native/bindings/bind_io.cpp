// The unit / up-axis / position-rule guesser (io/unit_guess.h). Guesses are
// plain dicts, so `motionpatch info --json` and build reports can print them.
#include <pybind11/stl.h>

#include "bindings/registry.h"
#include "common/error.h"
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

}  // namespace

MP_BINDINGS_ORDERED(io, 11) {
  m.def("guess_units", [](const mp::Database& raw) { return guess_dict(mp::guess_units(raw)); }, py::arg("raw"),
        "Units, up axis and position rule of a take read with position_mode='replace' and scale 1 (a dict with "
        "scale [m per file unit], unit, up, position_mode and the evidence).");

  m.def("read_bvh_units", [](const std::vector<std::string>& paths, double scale, const std::string& mode) {
    mp::UnitOptions o;
    o.scale = scale;
    o.guess_position_mode = mode == "auto";
    if (mode == "add") {
      o.position_mode = mp::PositionMode::Add;
    } else if (mode != "replace" && mode != "auto") {
      throw mp::Error("position_mode must be 'auto', 'replace' or 'add', not '" + mode + "'");
    }
    std::vector<mp::UnitRead> reads;
    {
      py::gil_scoped_release release;
      reads = mp::read_bvh_units(paths, o);
    }
    py::list out;
    for (mp::UnitRead& r : reads) out.append(py::make_tuple(std::move(r.db), guess_dict(r.guess)));
    return out;
  }, py::arg("paths"), py::arg("scale") = 0.0, py::arg("position_mode") = "auto",
     "[(Database in metres, +Y up, guess dict)] per file; scale <= 0 guesses it, position_mode 'auto' guesses "
     "the rule. Files of one skeleton share one scale.");
}
