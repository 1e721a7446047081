#pragma once
// The one error type of the core. Every failure that a user can cause (bad
// files, bad parameters, impossible layouts) throws mp::Error with a message
// that names the file, the line and what was expected; the Python bindings
// turn it into motionpatch.MotionPatchError.
#include <stdexcept>
#include <string>

namespace mp {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// "file:line: message" (line <= 0 leaves the line out).
std::string located(const std::string& file, long line, const std::string& message);

[[noreturn]] void fail(const std::string& message);
[[noreturn]] void fail_at(const std::string& file, long line, const std::string& message);

// Input checks that stay in release builds (never `assert` on user input).
inline void require(bool ok, const std::string& message) {
  if (!ok) fail(message);
}

}  // namespace mp
