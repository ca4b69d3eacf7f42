#include "support/process.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <vector>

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

std::string log_root() {
  const char* v = std::getenv("HIPODE_TEST_LOG_DIR");
  return v && *v ? std::string(v) : std::string(HIPODE_TEST_LOG_ROOT);
}

namespace {

// Folders made under the running test's own name, for HIPODE_TEST_KEEP_LOGS=failed.
std::vector<std::filesystem::path>& own_dirs() {
  static std::vector<std::filesystem::path> dirs;
  return dirs;
}

std::string current_test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  if (!info) return "";
  std::string name = std::string(info->test_suite_name()) + "." + info->name();
  for (char& c : name)
    if (c == '/') c = '_';
  return name;
}

class PruneLogsOfPassedTests : public ::testing::EmptyTestEventListener {
  void OnTestStart(const ::testing::TestInfo&) override { own_dirs().clear(); }
  void OnTestEnd(const ::testing::TestInfo& info) override {
    const char* keep = std::getenv("HIPODE_TEST_KEEP_LOGS");
    if (keep && std::string(keep) == "failed" && info.result() && info.result()->Passed()) {
      std::error_code ec;
      for (const auto& dir : own_dirs()) std::filesystem::remove_all(dir, ec);
    }
    own_dirs().clear();
  }
};

// Installed before gtest_main's RUN_ALL_TESTS (every process test links this file for make_log_dir).
[[maybe_unused]] const bool kPruneInstalled = [] {
  ::testing::UnitTest::GetInstance()->listeners().Append(new PruneLogsOfPassedTests);
  return true;
}();

}  // namespace

std::string make_log_dir(const std::string& test_name) {
  const std::filesystem::path root = log_root();
  std::filesystem::create_directories(root);
  // create_directory is atomic: two processes never get the same attempt folder.
  std::filesystem::path dir = root / test_name;
  for (int attempt = 2; !std::filesystem::create_directory(dir); ++attempt)
    dir = root / (test_name + ".attempt" + std::to_string(attempt));
  const std::string current = current_test_name();
  if (!current.empty() && test_name.rfind(current, 0) == 0) own_dirs().push_back(dir);
  std::cout << "logs: " << dir.string() << std::endl;
  return dir.string();
}

}  // namespace hipode::testing
