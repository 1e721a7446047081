#pragma once
// Where C++ tests find the shared mocap: $MOTIONPATCH_MOCAP, else
// ../shared/mocap next to the repository (MP_SOURCE_DIR is the repo root).
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

inline std::string mocap_dir() {
  const char* env = std::getenv("MOTIONPATCH_MOCAP");
  if (env && *env) return env;
  return std::string(MP_SOURCE_DIR) + "/../shared/mocap";
}

// True if the shared mocap file `relative` exists; otherwise says the test is
// skipped (the data is not part of the repository).
inline bool have_mocap_file(const std::string& relative) {
  if (std::ifstream(mocap_dir() + "/" + relative).good()) return true;
  std::fprintf(stderr, "  (skipped: %s not in %s)\n", relative.c_str(), mocap_dir().c_str());
  return false;
}
