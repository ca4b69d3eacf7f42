#include "support/process.hpp"

#include <filesystem>
#include <iostream>

#include <gtest/gtest.h>

namespace hipode::testing {

DumpOnFailure::~DumpOnFailure() {
  if (!::testing::Test::HasFailure()) return;
  for (const runtime::ChildProcess* p : processes_) {
    std::cerr << "----- " << p->label() << " stdout -----\n" << p->stdout_text() << "----- " << p->label()
              << " stderr -----\n" << p->stderr_text() << "-----\n";
  }
}

std::string make_log_dir(const std::string& test_name) {
  const std::string dir = std::string(HIPODE_TEST_LOG_ROOT) + "/" + test_name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace hipode::testing
