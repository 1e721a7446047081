#pragma once
// NumPy arrays -> mp::skeleton_from_arrays (motion/skeleton.h): the shape
// checks every binding that takes a skeleton as arrays shares.
#include <string>
#include <vector>

#include <pybind11/numpy.h>

#include "common/error.h"
#include "motion/skeleton.h"

namespace mp::bindings {

using DoubleArray = pybind11::array_t<double, pybind11::array::c_style | pybind11::array::forcecast>;

// `end_sites` None: no End Sites.
inline Skeleton skeleton_from_py(const std::vector<std::string>& names, const std::vector<int>& parents,
                                 const DoubleArray& offsets, const pybind11::object& end_sites,
                                 const std::string& root_channels = "XpYpZpZrXrYr",
                                 const std::string& joint_channels = "ZrXrYr") {
  const auto n = static_cast<pybind11::ssize_t>(names.size());
  auto rows = [n](const DoubleArray& a) { return a.ndim() == 2 && a.shape(0) == n && a.shape(1) == 3; };
  require(rows(offsets), "skeleton: offsets must be joints x 3 (" + std::to_string(n) + " x 3)");
  DoubleArray ends;
  if (!end_sites.is_none()) {
    ends = DoubleArray::ensure(end_sites);
    require(ends && rows(ends), "skeleton: end_sites must be joints x 3 (" + std::to_string(n) +
                                    " x 3, NaN rows where a joint has none)");
  }
  return skeleton_from_arrays(names, parents, offsets.data(), end_sites.is_none() ? nullptr : ends.data(),
                              root_channels, joint_channels);
}

}  // namespace mp::bindings
