// Whole writes for Python writers (motionpatch.files wraps these): the one
// atomic writer of common/file_io.h, so NumPy, matplotlib and JSON outputs get
// the same temporaries, permissions, symlink handling and errors as the core's.
#include <pybind11/pybind11.h>

#include "bindings/registry.h"
#include "common/file_io.h"

namespace py = pybind11;

MP_BINDINGS_ORDERED(common, 5) {
  m.def("write_file_atomically",
        [](const std::string& path, const py::bytes& data) {
          std::string bytes = data;
          py::gil_scoped_release release;
          mp::write_file_atomically(path, bytes);
        },
        py::arg("path"), py::arg("data"), "Write bytes to path as one unit (temp beside it, fsync, rename).");
  m.def("reserve_temp_file", &mp::reserve_temp_file, py::arg("target"), py::arg("suffix") = "",
        "Create an empty temporary beside target (name ends with suffix); fill it, then commit_temp_file.");
  m.def("commit_temp_file", &mp::commit_temp_file, py::arg("temp"), py::arg("target"),
        py::call_guard<py::gil_scoped_release>(), "fsync temp, keep target's permissions, rename it over target.");
  m.def("reserve_temp_folder", &mp::reserve_temp_folder, py::arg("target"),
        "Create an empty temporary folder beside target; fill it, then commit_temp_folder.");
  m.def("commit_temp_folder", &mp::commit_temp_folder, py::arg("temp"), py::arg("target"),
        py::call_guard<py::gil_scoped_release>(), "Swap the filled temporary folder with target in one rename.");
  m.def("discard_temp", &mp::discard_temp, py::arg("temp"), "Remove a temporary file or folder (no error if gone).");
  m.def("remove_stale_temps", &mp::remove_stale_temps, py::arg("target"),
        "Remove temporaries of target left by processes that are gone; returns how many.");
  m.def("check_write_target", &mp::check_write_target, py::arg("path"), py::arg("folder") = false,
        "Raise the error a write to path would raise (missing folder, folder/file mismatch).");
  m.def("resolve_write_target", &mp::resolve_write_target, py::arg("path"),
        "Where a write to path lands (symlinks followed).");
}
