#pragma once
// Each bindings/*.cpp file registers itself here, so adding a room's
// bindings never touches another file:   MP_BINDINGS(motion) { m.def(...); }
#include <functional>
#include <vector>

#include <pybind11/pybind11.h>

namespace mp::py {

using Binder = std::function<void(pybind11::module_&)>;
struct BinderEntry {
  const char* name;
  int order;  // lower runs first: classes other files use are bound early
  Binder binder;
};
std::vector<BinderEntry>& binders();

struct RegisterBinder {
  RegisterBinder(const char* name, int order, Binder b) { binders().push_back({name, order, std::move(b)}); }
};

}  // namespace mp::py

#define MP_BINDINGS_ORDERED(NAME, ORDER)                                                   \
  static void mp_bind_##NAME(pybind11::module_& m);                                        \
  static const ::mp::py::RegisterBinder mp_register_##NAME(#NAME, ORDER, &mp_bind_##NAME); \
  static void mp_bind_##NAME(pybind11::module_& m)
#define MP_BINDINGS(NAME) MP_BINDINGS_ORDERED(NAME, 50)
