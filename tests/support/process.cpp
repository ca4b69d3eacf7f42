#include "support/process.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>

#include <gtest/gtest.h>

namespace hipode::testing {

DumpOnFailure::~DumpOnFailure() {
  if (!::testing::Test::HasFailure()) return;
  for (const runtime::ChildProcess* p : processes_) {
    std::cerr << "----- " << p->label() << " stdout -----\n" << p->stdout_text() << "----- " << p->label()
              << " stderr -----\n" << p->stderr_text() << "-----\n";
  }
}

int time_scale() {
  static const int scale = [] {
    const char* v = std::getenv("HIPODE_TEST_TIME_SCALE");
    const int n = v ? std::atoi(v) : 1;
    return n >= 1 && n <= 100 ? n : 1;
  }();
  return scale;
}

bool process_running(int pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  const std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const auto close = text.rfind(')');  // the state follows the command name in parentheses
  return close != std::string::npos && close + 2 < text.size() && text[close + 2] != 'Z';
}

std::string make_log_dir(const std::string& test_name) {
  const std::string dir = std::string(HIPODE_TEST_LOG_ROOT) + "/" + test_name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace hipode::testing
