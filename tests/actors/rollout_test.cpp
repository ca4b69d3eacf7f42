// Task episodes recorded as D4RL rows, written and read back: the file reproduces the episodes
// (rewards recomputed from infos/qpos, observations from infos/qpos and infos/qvel).
#include "actors/rollout.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "data/d4rl_hdf5.hpp"

namespace hipode::actors {
namespace {

namespace fs = std::filesystem;
using data::Dataset;
using data::DatasetShape;
using data::EpisodeRange;
using data::read_d4rl;
using data::ReadOptions;
using data::write_d4rl;
using tasks::Task;
using tasks::TaskId;

Dataset record_random(const std::shared_ptr<const Task>& task, int episodes, std::uint64_t seed,
                      std::vector<EpisodeStats>* stats = nullptr) {
  tasks::Episode episode(task);
  Dataset d(dataset_shape(*task));
  const Policy policy = uniform_random_policy(*task, seed);
  for (int e = 0; e < episodes; ++e) {
    const EpisodeStats s = record_episode(episode, seed * 1000 + e, policy, d);
    if (stats) stats->push_back(s);
  }
  d.metadata["task"] = task->name();
  d.metadata["policy"] = std::string("uniform random");
  d.metadata["seed"] = static_cast<std::int64_t>(seed);
  return d;
}

TEST(RolloutTest, HopperFileReproducesTheEpisodes) {
  auto task = Task::make(TaskId::kHopper);
  std::vector<EpisodeStats> stats;
  const Dataset recorded = record_random(task, 30, 5, &stats);
  const fs::path file = fs::temp_directory_path() / ("hipode_rollout_" + std::to_string(::getpid()) + ".hdf5");
  write_d4rl(file.string(), recorded);
  ReadOptions options;
  options.expected_observation_dim = 11;
  options.expected_action_dim = 3;
  options.require_infos = true;
  const Dataset d = read_d4rl(file.string(), options);
  fs::remove(file);

  const auto episodes = segment_episodes(d);
  ASSERT_EQ(episodes.size(), stats.size());
  const tasks::TaskFacts& facts = task->facts();
  std::vector<double> obs(11);
  for (std::size_t e = 0; e < episodes.size(); ++e) {
    const EpisodeRange& range = episodes[e];
    ASSERT_EQ(static_cast<int>(range.size()), stats[e].length);
    EXPECT_TRUE(range.terminal);  // random hoppers fall
    double total = 0;
    for (std::size_t i = range.begin; i < range.end; ++i) {
      total += d.rewards[i];
      const std::span<const double> qpos(d.qpos.data() + i * 6, 6), qvel(d.qvel.data() + i * 6, 6);
      tasks::compute_observation(facts, qpos, qvel, obs);
      for (int k = 0; k < 11; ++k) ASSERT_EQ(static_cast<float>(obs[k]), d.observation(i)[k]);
      if (i + 1 == range.end) continue;
      // The next row's state is this row's successor: rebuild the reward from states.
      for (int k = 0; k < 11; ++k) ASSERT_EQ(d.next_observation(i)[k], d.observation(i + 1)[k]);
      const std::vector<double> action(d.action(i).begin(), d.action(i).end());
      const std::span<const double> qpos_next(d.qpos.data() + (i + 1) * 6, 6), qvel_next(d.qvel.data() + (i + 1) * 6, 6);
      const double reward = tasks::compute_reward(facts, task->dt(), qpos, action, qpos_next, qvel_next).total();
      ASSERT_EQ(static_cast<float>(reward), d.rewards[i]) << "row " << i;
      ASSERT_TRUE(tasks::is_healthy(facts, qpos_next, qvel_next));
    }
    EXPECT_NEAR(total, stats[e].episode_return, 1e-3);
  }
  EXPECT_EQ(std::get<std::string>(d.metadata.at("task")), "hopper");
}

TEST(RolloutTest, HalfCheetahEpisodesEndInTimeoutsOnly) {
  auto task = Task::make(TaskId::kHalfCheetah);
  const Dataset d = record_random(task, 2, 3);
  ASSERT_EQ(d.size(), 2000u);
  const auto episodes = segment_episodes(d);
  ASSERT_EQ(episodes.size(), 2u);
  for (const EpisodeRange& e : episodes) {
    EXPECT_EQ(e.size(), 1000u);
    EXPECT_TRUE(e.timeout);
    EXPECT_FALSE(e.terminal);
  }
  for (auto t : d.terminals) ASSERT_EQ(t, 0);
}

TEST(RolloutTest, SameSeedsGiveTheSameRows) {
  auto task = Task::make(TaskId::kWalker2d);
  const Dataset a = record_random(task, 5, 9), b = record_random(task, 5, 9), c = record_random(task, 5, 10);
  EXPECT_EQ(a.observations, b.observations);
  EXPECT_EQ(a.actions, b.actions);
  EXPECT_EQ(a.rewards, b.rewards);
  EXPECT_NE(a.actions, c.actions);
}

TEST(RolloutTest, MaxStepsCutsAnEpisodeWithoutFlags) {
  auto task = Task::make(TaskId::kHalfCheetah);
  tasks::Episode episode(task);
  Dataset d(dataset_shape(*task, false));
  const EpisodeStats s = record_episode(episode, 1, uniform_random_policy(*task, 1), d, 10);
  EXPECT_EQ(s.length, 10);
  EXPECT_EQ(d.size(), 10u);
  EXPECT_TRUE(d.qpos.empty());
  EXPECT_FALSE(segment_episodes(d).back().complete());
  Dataset wrong(DatasetShape{3, 3, 0, 0});
  EXPECT_THROW(record_episode(episode, 1, uniform_random_policy(*task, 1), wrong), std::invalid_argument);
}

}  // namespace
}  // namespace hipode::actors
