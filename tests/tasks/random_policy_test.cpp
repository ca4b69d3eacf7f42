// Uniform random policy returns against Gym's documented figures (see common/tasks/README.md).
#include "tasks/task.hpp"

#include <gtest/gtest.h>

#include <cstdio>

#include "random/xoshiro256.hpp"

namespace hipode::tasks {
namespace {

struct RandomPolicyStats {
  double mean_return = 0;
  double mean_length = 0;
  int episodes = 0;
};

RandomPolicyStats run_random_policy(TaskId id, int episodes, std::uint64_t seed) {
  auto task = Task::make(id);
  Episode episode(task);
  Rng action_rng(seed);
  std::vector<double> action(task->action_dim());
  RandomPolicyStats stats;
  for (int e = 0; e < episodes; ++e) {
    episode.reset(seed * 100003 + e);
    double total = 0;
    while (!episode.done()) {
      sample_uniform_action(*task, action_rng, action);
      total += episode.step(std::span<const double>(action)).reward;
    }
    stats.mean_return += total / episodes;
    stats.mean_length += static_cast<double>(episode.steps()) / episodes;
  }
  stats.episodes = episodes;
  return stats;
}

void report(const char* name, const RandomPolicyStats& s) {
  std::printf("[ random   ] %-11s %4d episodes: mean return %8.2f, mean length %7.1f\n", name, s.episodes,
              s.mean_return, s.mean_length);
  ::testing::Test::RecordProperty(std::string(name) + "_random_return", std::to_string(s.mean_return));
}

TEST(RandomPolicyTest, HopperReturnsAbout18InAbout20Steps) {
  const RandomPolicyStats s = run_random_policy(TaskId::kHopper, 500, 1);
  report("hopper", s);
  EXPECT_GT(s.mean_return, 14.0);
  EXPECT_LT(s.mean_return, 23.0);
  EXPECT_GT(s.mean_length, 14.0);
  EXPECT_LT(s.mean_length, 28.0);
}

TEST(RandomPolicyTest, HalfCheetahReturnsAboutMinus290Per1000Steps) {
  const RandomPolicyStats s = run_random_policy(TaskId::kHalfCheetah, 20, 2);
  report("halfcheetah", s);
  EXPECT_EQ(s.mean_length, 1000.0);
  EXPECT_GT(s.mean_return, -360.0);
  EXPECT_LT(s.mean_return, -220.0);
}

TEST(RandomPolicyTest, Walker2dReturnsAreSmall) {
  const RandomPolicyStats s = run_random_policy(TaskId::kWalker2d, 500, 3);
  report("walker2d", s);
  EXPECT_GT(s.mean_return, -5.0);
  EXPECT_LT(s.mean_return, 25.0);
  EXPECT_LT(s.mean_length, 100.0);
}

// The tasks' transforms draw from the project's one generator (tests/nn/rng_test.cpp pins it).
TEST(TasksRng, DrawsFromTheOneGenerator) {
  Rng rng(42);
  random::Xoshiro256 core(42);
  for (int i = 0; i < 5; ++i) ASSERT_EQ(rng.next_u64(), core.next_u64());
  EXPECT_EQ(rng.uniform(), double(core.next_u64() >> 11) * 0x1.0p-53);
}

}  // namespace
}  // namespace hipode::tasks
