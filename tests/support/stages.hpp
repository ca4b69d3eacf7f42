// Helpers shared by the whole-process tests of the stages: executable paths, bus arguments,
// the JSON a stage prints last, the current test's name, small hopper datasets and their comparison.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "actors/rollout.hpp"
#include "data/dataset.hpp"
#include "support/process.hpp"
#include "tasks/task.hpp"

namespace hipode::testing {

inline std::string bin(const std::string& executable) { return std::string(HIPODE_BIN_DIR) + "/" + executable; }

inline std::vector<std::string> bus_args(const std::string& vendor, int domain) {
  return {"--dds", vendor, "--domain", std::to_string(domain), "--network", "loopback"};
}

inline std::vector<std::string> operator+(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

inline std::string test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "." + info->name();
  for (char& c : name)
    if (c == '/') c = '_';
  return name;
}

// The JSON object a stage run with --json prints as its last stdout line.
inline nlohmann::json last_json(const Process& p) {
  try {
    return nlohmann::json::parse(p.last_stdout_line());
  } catch (const std::exception&) {
    ADD_FAILURE() << p.label() << " printed no JSON; stderr:\n" << p.stderr_text();
    return nlohmann::json::object();
  }
}

// `rows` hopper transitions of random-policy episodes (actors::record_random_rows).
inline data::Dataset random_hopper(size_t rows, uint64_t seed, bool with_infos = true) {
  return actors::record_random_rows(tasks::Task::make("hopper"), rows, seed, with_infos);
}

// The same transitions, row for row (a stage made again, a run resumed).
inline void expect_same_rows(const data::Dataset& a, const data::Dataset& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.observations, b.observations);
  EXPECT_EQ(a.actions, b.actions);
  EXPECT_EQ(a.rewards, b.rewards);
  EXPECT_EQ(a.next_observations, b.next_observations);
  EXPECT_EQ(a.terminals, b.terminals);
  EXPECT_EQ(a.timeouts, b.timeouts);
}

}  // namespace hipode::testing
