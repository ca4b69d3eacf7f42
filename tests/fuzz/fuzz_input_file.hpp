// The fuzz input as a file, for readers that take a path (checkpoints, YAML descriptions): one
// file per process in /dev/shm (fast), rewritten for every input.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

// A scratch path of this process: HIPODE_FUZZ_SCRATCH + suffix when set (deploy/fuzz.sh sets one
// per target and removes it after; with --ci a fixed one), else one named by the pid. The path
// reaches the readers' error messages and HDF5's own string handling, so a path of another length
// is other coverage (loop counts, compared bytes), and the corpus a fixed seed grows differed from
// run to run (fuzz_d4rl_reader: 45, 22, 41).
inline std::string fuzz_scratch_path(const std::string& suffix) {
  const char* fixed = std::getenv("HIPODE_FUZZ_SCRATCH");
  return (fixed && *fixed ? std::string(fixed) : "/dev/shm/hipode-fuzz-" + std::to_string(::getpid())) + suffix;
}

inline std::string fuzz_input_file(const uint8_t* data, size_t size, const char* suffix) {
  static const std::string path = fuzz_scratch_path(suffix);
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) __builtin_trap();
  if (size) std::fwrite(data, 1, size, f);
  std::fclose(f);
  return path;
}
