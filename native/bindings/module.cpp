// motionpatch._core: the thin pybind11 layer over the C++ core. Every core
// failure (mp::Error) becomes motionpatch.MotionPatchError.
#include <algorithm>

#include <pybind11/pybind11.h>

#include "bindings/registry.h"
#include "common/error.h"
#include "common/progress.h"

namespace mp::py {
std::vector<BinderEntry>& binders() {
  static std::vector<BinderEntry> list;
  return list;
}
}  // namespace mp::py

PYBIND11_MODULE(_core, m) {
  m.doc() = "MotionPatch native core";
  m.attr("__version__") = MP_VERSION;
  pybind11::register_exception<mp::Error>(m, "MotionPatchError", PyExc_RuntimeError);
  pybind11::register_exception<mp::Cancelled>(m, "Cancelled", PyExc_Exception);
  auto& list = mp::py::binders();
  std::stable_sort(list.begin(), list.end(), [](const auto& a, const auto& b) { return a.order < b.order; });
  for (auto& entry : list) entry.binder(m);
}
