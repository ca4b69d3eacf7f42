#pragma once
// The commit a program was built from, for its --version and the experiment's records (which would
// otherwise name only the checkout the runner read its description from). cmake/build_stamp.cmake
// writes it at every build; only the programs an experiment runs link it (hipode_build_stamp), so
// a new commit relinks those alone.
#include <string>

#include "runtime/build_info.hpp"

namespace hipode::runtime {

// "<sha>", "<sha>-dirty" if the tracked files differed from it, "unknown" outside git.
const char* build_commit();

// What --version prints: "hipode-learn commit <sha>, portable-fma 3, x86-64-v4, gcc 12.2.0".
inline std::string version_text(const std::string& program) {
  return program + " commit " + build_commit() + ", " + arithmetic() + ", " + build_isa() + ", gcc " +
         compiler_version();
}

}  // namespace hipode::runtime
