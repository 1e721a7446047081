#include "common/error.h"

namespace mp {

std::string located(const std::string& file, long line, const std::string& message) {
  std::string out = file.empty() ? std::string("<input>") : file;
  if (line > 0) out += ":" + std::to_string(line);
  out += ": ";
  out += message;
  return out;
}

void fail(const std::string& message) { throw Error(message); }

void fail_at(const std::string& file, long line, const std::string& message) {
  throw Error(located(file, line, message));
}

}  // namespace mp
