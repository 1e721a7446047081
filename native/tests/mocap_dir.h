#pragma once
// Where C++ tests find the shared mocap: $MOTIONPATCH_MOCAP, else
// ../shared/mocap next to the repository (MP_SOURCE_DIR is the repo root).
#include <cstdlib>
#include <string>

inline std::string mocap_dir() {
  const char* env = std::getenv("MOTIONPATCH_MOCAP");
  if (env && *env) return env;
  return std::string(MP_SOURCE_DIR) + "/../shared/mocap";
}
