#pragma once
// Adapts a Python callable `progress(stage: str, fraction: float) -> bool|None`
// to mp::Progress. Returning True from the callable asks the core to cancel.
// The callable is invoked with the GIL held; core work runs without it.
#include <pybind11/pybind11.h>

#include "common/progress.h"

namespace mp::py {

class PyProgress : public mp::Progress {
 public:
  explicit PyProgress(pybind11::object callback) : callback_(std::move(callback)) {}
  void report(const std::string& stage, double fraction) override {
    if (callback_.is_none()) return;
    pybind11::gil_scoped_acquire gil;
    pybind11::object r = callback_(stage, fraction);
    if (!r.is_none() && r.cast<bool>()) cancel_ = true;
  }
  bool cancelled() const override { return cancel_; }

 private:
  pybind11::object callback_;
  bool cancel_ = false;
};

}  // namespace mp::py
