// Episode semantics: determinism, reset noise, reward, termination and truncation rules.
#include "tasks/task.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <thread>

namespace hipode::tasks {

// For ctest's listing ("GetParam() = hopper"); in the enum's namespace so gtest finds it.
void PrintTo(TaskId id, std::ostream* os) { *os << task_facts(id).name; }

namespace {

struct Trajectory {
  std::vector<double> observations;  // (steps + 1) x obs
  std::vector<double> rewards;       // (steps)
  std::vector<double> qpos;          // (steps + 1) x nq
  std::vector<int> flags;            // terminated * 2 + truncated per step
};

Trajectory run(const std::shared_ptr<const Task>& task, std::uint64_t reset_seed,
               std::uint64_t action_seed, int max_steps) {
  Episode episode(task);
  Rng action_rng(action_seed);
  std::vector<double> action(task->action_dim());
  Trajectory t;
  episode.reset(reset_seed);
  auto record = [&] {
    t.observations.insert(t.observations.end(), episode.observation().begin(), episode.observation().end());
    t.qpos.insert(t.qpos.end(), episode.qpos().begin(), episode.qpos().end());
  };
  record();
  for (int i = 0; i < max_steps && !episode.done(); ++i) {
    sample_uniform_action(*task, action_rng, action);
    const StepResult r = episode.step(std::span<const double>(action));
    t.rewards.push_back(r.reward);
    t.flags.push_back(r.terminated * 2 + r.truncated);
    record();
  }
  return t;
}

bool bit_identical(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

class EveryTask : public ::testing::TestWithParam<TaskId> {};

TEST_P(EveryTask, SameSeedGivesBitIdenticalTrajectories) {
  auto task = Task::make(GetParam());
  const Trajectory a = run(task, 7, 11, 200);
  const Trajectory b = run(task, 7, 11, 200);
  EXPECT_TRUE(bit_identical(a.observations, b.observations));
  EXPECT_TRUE(bit_identical(a.rewards, b.rewards));
  EXPECT_TRUE(bit_identical(a.qpos, b.qpos));
  EXPECT_EQ(a.flags, b.flags);
  // Another reset seed changes the start state.
  const Trajectory c = run(task, 8, 11, 200);
  EXPECT_FALSE(bit_identical(a.observations, c.observations));
}

TEST_P(EveryTask, EpisodesInOtherThreadsOverOneModelAreBitIdentical) {
  auto task = Task::make(GetParam());
  const Trajectory reference = run(task, 3, 4, 100);
  Trajectory in_thread_a, in_thread_b;
  std::thread ta([&] { in_thread_a = run(task, 3, 4, 100); });
  std::thread tb([&] { in_thread_b = run(task, 3, 4, 100); });
  ta.join();
  tb.join();
  EXPECT_TRUE(bit_identical(reference.observations, in_thread_a.observations));
  EXPECT_TRUE(bit_identical(reference.observations, in_thread_b.observations));
}

TEST_P(EveryTask, ResetNoiseIsWithinTheDocumentedScale) {
  auto task = Task::make(GetParam());
  const TaskFacts& facts = task->facts();
  const mjModel* m = task->model();
  Episode episode(task);
  double max_qvel = 0;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    episode.reset(seed);
    EXPECT_EQ(episode.steps(), 0);
    for (int i = 0; i < m->nq; ++i)
      ASSERT_LE(std::abs(episode.qpos()[i] - m->qpos0[i]), facts.qpos_noise_scale) << i;
    for (int i = 0; i < m->nv; ++i) {
      max_qvel = std::max(max_qvel, std::abs(episode.qvel()[i]));
      if (facts.qvel_noise == NoiseKind::kUniform) {
        ASSERT_LE(std::abs(episode.qvel()[i]), facts.qvel_noise_scale);
      }
    }
  }
  // Normal noise (halfcheetah) exceeds one standard deviation somewhere in 1800 draws.
  if (facts.qvel_noise == NoiseKind::kNormal) EXPECT_GT(max_qvel, 2.0 * facts.qvel_noise_scale);
  else EXPECT_GT(max_qvel, 0.9 * facts.qvel_noise_scale);
}

TEST_P(EveryTask, ObservationIsQposWithoutRootxThenClippedQvel) {
  auto task = Task::make(GetParam());
  Episode episode(task);
  Rng rng(5);
  std::vector<double> action(task->action_dim());
  episode.reset(1);
  for (int i = 0; i < 50 && !episode.done(); ++i) {
    sample_uniform_action(*task, rng, action);
    episode.step(std::span<const double>(action));
    const auto obs = episode.observation();
    const int nq = task->nq();
    for (int k = 1; k < nq; ++k) ASSERT_EQ(obs[k - 1], episode.qpos()[k]);
    const double clip = task->facts().observation_velocity_clip;
    for (int k = 0; k < task->nv(); ++k) ASSERT_EQ(obs[nq - 1 + k], std::clamp(episode.qvel()[k], -clip, clip));
  }
}

// Gym v4's reward written out again, independently of compute_reward.
double gym_reward(TaskId id, double x_before, double x_after, const std::vector<double>& action) {
  double sum_sq = 0;
  for (double a : action) sum_sq += a * a;
  switch (id) {
    case TaskId::kHopper: return (x_after - x_before) / 0.008 + 1.0 - 1e-3 * sum_sq;
    case TaskId::kWalker2d: return (x_after - x_before) / 0.008 + 1.0 - 1e-3 * sum_sq;
    case TaskId::kHalfCheetah: return (x_after - x_before) / 0.05 - 0.1 * sum_sq;
  }
  return NAN;
}

TEST_P(EveryTask, RewardRecomputedFromStatesAgreesWithTheStep) {
  auto task = Task::make(GetParam());
  Episode episode(task);
  Rng rng(9);
  std::vector<double> action(task->action_dim());
  int checked = 0;
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    episode.reset(seed);
    while (!episode.done() && episode.steps() < 300) {
      sample_uniform_action(*task, rng, action);
      const std::vector<double> qpos_before(episode.qpos().begin(), episode.qpos().end());
      const StepResult r = episode.step(std::span<const double>(action));
      const std::vector<double> qpos_after(episode.qpos().begin(), episode.qpos().end());
      const std::vector<double> qvel_after(episode.qvel().begin(), episode.qvel().end());
      const RewardTerms terms =
          compute_reward(task->facts(), task->dt(), qpos_before, action, qpos_after, qvel_after);
      ASSERT_EQ(terms.total(), r.reward);
      ASSERT_NEAR(gym_reward(GetParam(), qpos_before[0], qpos_after[0], action), r.reward, 1e-9);
      ASSERT_EQ(r.terminated, !is_healthy(task->facts(), qpos_after, qvel_after));
      ++checked;
    }
  }
  EXPECT_GT(checked, 50);
}

TEST_P(EveryTask, StepAfterTheEndOrBeforeResetIsAnError) {
  auto task = Task::make(GetParam());
  Episode episode(task);
  std::vector<double> action(task->action_dim(), 0.0);
  EXPECT_THROW(episode.step(std::span<const double>(action)), std::logic_error);
  episode.reset(0);
  std::vector<double> wrong(task->action_dim() + 1, 0.0);
  EXPECT_THROW(episode.step(std::span<const double>(wrong)), std::invalid_argument);
  while (!episode.done()) episode.step(std::span<const double>(action));
  EXPECT_THROW(episode.step(std::span<const double>(action)), std::logic_error);
}

INSTANTIATE_TEST_SUITE_P(Tasks, EveryTask,
                         ::testing::Values(TaskId::kHopper, TaskId::kHalfCheetah, TaskId::kWalker2d),
                         [](const auto& info) { return task_facts(info.param).name; });

TEST(EpisodeTest, HalfCheetahNeverTerminatesAndTruncatesAt1000) {
  auto task = Task::make(TaskId::kHalfCheetah);
  for (std::uint64_t seed = 0; seed < 2; ++seed) {
    const Trajectory t = run(task, seed, seed + 100, 2000);
    ASSERT_EQ(t.rewards.size(), 1000u);
    for (std::size_t i = 0; i + 1 < t.flags.size(); ++i) ASSERT_EQ(t.flags[i], 0) << i;
    EXPECT_EQ(t.flags.back(), 1);  // truncated, not terminated
  }
  // Even upside down it does not terminate.
  Episode episode(task);
  episode.reset(0);
  std::vector<double> qpos(episode.qpos().begin(), episode.qpos().end());
  std::vector<double> qvel(episode.qvel().begin(), episode.qvel().end());
  qpos[2] = M_PI;
  qvel[0] = 1000;
  episode.set_state(qpos, qvel);
  std::vector<double> action(6, 0.0);
  EXPECT_FALSE(episode.step(std::span<const double>(action)).terminated);
}

TEST(EpisodeTest, HealthRules) {
  const TaskFacts& hopper = task_facts(TaskId::kHopper);
  std::vector<double> qpos{0.0, 1.25, 0.0, 0.0, 0.0, 0.0};
  std::vector<double> qvel(6, 0.0);
  EXPECT_TRUE(is_healthy(hopper, qpos, qvel));
  qpos[1] = 0.7;  // z must exceed 0.7
  EXPECT_FALSE(is_healthy(hopper, qpos, qvel));
  qpos[1] = 1.25;
  qpos[2] = 0.2;  // |angle| < 0.2
  EXPECT_FALSE(is_healthy(hopper, qpos, qvel));
  qpos[2] = -0.19;
  EXPECT_TRUE(is_healthy(hopper, qpos, qvel));
  qpos[0] = 1e6;  // rootx is not part of the state range check
  EXPECT_TRUE(is_healthy(hopper, qpos, qvel));
  qvel[0] = 100.0;  // but qvel (including x velocity) is
  EXPECT_FALSE(is_healthy(hopper, qpos, qvel));
  qvel[0] = 99.0;
  qpos[4] = -100.5;
  EXPECT_FALSE(is_healthy(hopper, qpos, qvel));

  const TaskFacts& walker = task_facts(TaskId::kWalker2d);
  std::vector<double> wq{0.0, 1.25, 0.0, 0, 0, 0, 0, 0, 0};
  std::vector<double> wv(9, 0.0);
  EXPECT_TRUE(is_healthy(walker, wq, wv));
  wv[3] = 1e4;  // walker has no state range
  EXPECT_TRUE(is_healthy(walker, wq, wv));
  wq[1] = 2.0;
  EXPECT_FALSE(is_healthy(walker, wq, wv));
  wq[1] = 0.8;
  EXPECT_FALSE(is_healthy(walker, wq, wv));
  wq[1] = 1.0;
  wq[2] = -1.0;
  EXPECT_FALSE(is_healthy(walker, wq, wv));
  wq[2] = 0.99;
  EXPECT_TRUE(is_healthy(walker, wq, wv));

  const TaskFacts& cheetah = task_facts(TaskId::kHalfCheetah);
  std::vector<double> cq(9, 0.0);
  cq[1] = -5.0;
  EXPECT_TRUE(is_healthy(cheetah, cq, wv));
}

TEST(EpisodeTest, UnhealthyEpisodesTerminateAndStillPayTheHealthyReward) {
  for (TaskId id : {TaskId::kHopper, TaskId::kWalker2d}) {
    auto task = Task::make(id);
    SCOPED_TRACE(task->name());
    Episode episode(task);
    Rng rng(1);
    std::vector<double> action(task->action_dim());
    int terminated = 0;
    for (std::uint64_t seed = 0; seed < 20; ++seed) {
      episode.reset(seed);
      StepResult r{};
      while (!episode.done()) {
        sample_uniform_action(*task, rng, action);
        r = episode.step(std::span<const double>(action));
        if (!r.done()) {
          ASSERT_TRUE(is_healthy(task->facts(), episode.qpos(), episode.qvel()));
        }
      }
      if (r.terminated) {
        ++terminated;
        EXPECT_FALSE(is_healthy(task->facts(), episode.qpos(), episode.qvel()));
        EXPECT_EQ(r.terms.healthy_reward, 1.0);
        EXPECT_LT(episode.steps(), 1000);
      }
    }
    // A random policy falls well before the limit.
    EXPECT_EQ(terminated, 20);
  }
}

TEST(EpisodeTest, TruncationAtTheStepLimitIsNotTermination) {
  TaskFacts facts = task_facts(TaskId::kHopper);
  facts.max_episode_steps = 5;  // short limit: a hopper survives 5 steps of zero torque
  auto task = Task::from_xml(facts, embedded_model_xml(facts.model_file));
  Episode episode(task);
  episode.reset(0);
  std::vector<double> zero(3, 0.0);
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(episode.step(std::span<const double>(zero)).done());
  const StepResult last = episode.step(std::span<const double>(zero));
  EXPECT_TRUE(last.truncated);
  EXPECT_FALSE(last.terminated);
  EXPECT_EQ(episode.steps(), 5);
}

TEST(EpisodeTest, FloatAndDoubleActionsGiveTheSameStep) {
  auto task = Task::make(TaskId::kHopper);
  Episode a(task), b(task);
  a.reset(3);
  b.reset(3);
  const std::vector<float> action_f{0.5f, -0.25f, 0.125f};
  const std::vector<double> action_d{0.5, -0.25, 0.125};
  const StepResult ra = a.step(std::span<const float>(action_f));
  const StepResult rb = b.step(std::span<const double>(action_d));
  EXPECT_EQ(ra.reward, rb.reward);
  EXPECT_TRUE(std::equal(a.qpos().begin(), a.qpos().end(), b.qpos().begin()));
}

TEST(EpisodeTest, SetStateRestoresObservation) {
  auto task = Task::make(TaskId::kWalker2d);
  Episode a(task), b(task);
  a.reset(1);
  b.reset(2);
  std::vector<double> action(6, 0.3);
  for (int i = 0; i < 10; ++i) a.step(std::span<const double>(action));
  b.set_state(a.qpos(), a.qvel());
  EXPECT_TRUE(std::equal(a.observation().begin(), a.observation().end(), b.observation().begin()));
  // Branching from a saved state follows the same physics up to solver warm start.
  const StepResult ra = a.step(std::span<const double>(action));
  const StepResult rb = b.step(std::span<const double>(action));
  EXPECT_NEAR(ra.reward, rb.reward, 1e-3);
}

}  // namespace
}  // namespace hipode::tasks
