// A Database from caller-owned arrays: lets the Blender add-on hand the crowd
// runtime's output (one take per character) to the retargeting core without a
// BVH round trip.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <string>
#include <utility>
#include <vector>

#include "bindings/registry.h"
#include "common/error.h"
#include "motion/database.h"

namespace py = pybind11;

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

MP_BINDINGS(addon_retarget) {
  m.def("database_from_arrays", [](const mp::Skeleton& skeleton, Array rotations, Array translations, double fps,
                                   const std::vector<std::pair<std::string, int>>& takes) {
    const py::ssize_t J = skeleton.size();
    mp::require(rotations.ndim() == 3 && rotations.shape(1) == J && rotations.shape(2) == 4,
                "database_from_arrays: rotations must be frames x " + std::to_string(J) + " x 4 (w, x, y, z)");
    const py::ssize_t F = rotations.shape(0);
    mp::require(translations.ndim() == 3 && translations.shape(0) == F && translations.shape(1) == J &&
                    translations.shape(2) == 3,
                "database_from_arrays: translations must be " + std::to_string(F) + " x " + std::to_string(J) +
                    " x 3 (local, file axes)");
    mp::require(fps > 0.0, "database_from_arrays: fps must be positive");
    mp::Database d;
    d.skeleton = skeleton;
    d.fps = fps;
    d.resize_frames(static_cast<int>(F));
    std::copy(rotations.data(), rotations.data() + F * J * 4, d.rotations.begin());
    std::copy(translations.data(), translations.data() + F * J * 3, d.translations.begin());
    int first = 0;
    for (const auto& [name, count] : takes) {
      mp::require(count > 0, "database_from_arrays: take '" + name + "' has no frames");
      d.takes.push_back({name, first, count});
      first += count;
    }
    mp::require(first == F, "database_from_arrays: the takes cover " + std::to_string(first) + " frames, the arrays " +
                                std::to_string(F));
    d.validate();
    return d;
  }, py::arg("skeleton"), py::arg("rotations"), py::arg("translations"), py::arg("fps"), py::arg("takes"),
     "A Database from arrays: rotations F x J x 4 local (w, x, y, z), translations F x J x 3 local (file axes), "
     "takes [(name, frame count)] in order covering all frames.");
}
