// The online SAC learner (common/nn/learners/sac.hpp): it learns (the point-mass LQR problem,
// whose optimum is known, and a short Hopper run), a checkpoint resumes bit for bit (also in
// the middle of an episode and with the replay ring wrapped), damaged or foreign checkpoints
// are clear errors, and policy files give back the trained actor.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include <unistd.h>

#include "nn/learners/sac.hpp"
#include "point_mass_lqr.hpp"
#include "tasks/task.hpp"

namespace hipode::nn {
namespace {

namespace fs = std::filesystem;
using testing::PointMassLqr;

// The point mass as an online environment: episodes of `horizon` steps, never terminal.
class PointMassEnv final : public OnlineEnv {
 public:
  explicit PointMassEnv(const PointMassLqr& lqr, int horizon = 80) : lqr_(lqr), horizon_(horizon) {}
  int obs_dim() const override { return 2; }
  int act_dim() const override { return 1; }
  void reset(std::uint64_t seed, std::span<float> obs) override {
    Rng rng(seed);
    state_ = lqr_.initial_state(rng);
    t_ = 0;
    write(obs);
  }
  EnvStep step(std::span<const float> action, std::span<float> next_obs) override {
    const double a = action[0];
    const double reward = lqr_.reward(state_, a);
    state_ = lqr_.step(state_, a);
    write(next_obs);
    return {static_cast<float>(reward), false, ++t_ >= horizon_};
  }

 private:
  void write(std::span<float> obs) const {
    obs[0] = static_cast<float>(state_(0));
    obs[1] = static_cast<float>(state_(1));
  }
  const PointMassLqr& lqr_;
  int horizon_;
  Eigen::Vector2d state_ = Eigen::Vector2d::Zero();
  int t_ = 0;
};

// Small and fast settings; the algorithm is the default one.
SacOnlineConfig small_config(std::uint64_t seed) {
  SacOnlineConfig c;
  c.sac.actor_hidden = c.sac.critic_hidden = {64, 64};
  c.sac.seed = seed;
  c.batch_size = 64;
  c.start_steps = 500;
  c.update_after = 200;
  return c;
}

std::string temp_path(const std::string& name) {
  return (fs::temp_directory_path() / ("hipode_online_" + std::to_string(::getpid()) + "_" + name)).string();
}

std::vector<char> file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::string& path, const std::vector<char>& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// ---- It learns ----------------------------------------------------------------------------

TEST(SacOnline, PointMassApproachesTheLqrOptimum) {
  const PointMassLqr lqr;
  PointMassEnv env(lqr);
  SacOnlineConfig config = small_config(3);
  config.sac.max_action = lqr.max_action;
  config.sac.discount = static_cast<float>(lqr.gamma);  // so the LQR policy is SAC's optimum (minus entropy)
  SacOnlineTrainer trainer(config, env);
  for (int i = 0; i < 6000; ++i) trainer.step();

  Matrix obs(2, 1), action;
  auto learned = [&](const Eigen::Vector2d& s) {
    obs << static_cast<float>(s(0)), static_cast<float>(s(1));
    trainer.learner().act(obs, action);
    return static_cast<double>(action(0, 0));
  };
  Rng random_rng(11);
  auto random = [&](const Eigen::Vector2d&) { return static_cast<double>(random_rng.uniform(-2.0f, 2.0f)); };
  const double optimal = lqr.evaluate([&](const Eigen::Vector2d& s) { return lqr.optimal_action(s); });
  const double random_return = lqr.evaluate(random);
  const double learned_return = lqr.evaluate(learned);
  const double gap_closed = (learned_return - random_return) / (optimal - random_return);
  std::printf("[ lqr      ] random %.4f  sac %.4f  optimal %.4f  gap closed %.3f\n", random_return, learned_return,
              optimal, gap_closed);
  EXPECT_GT(gap_closed, 0.9);
}

TEST(SacOnline, ShortHopperRunBeatsTheRandomPolicy) {
  auto task = tasks::Task::make("hopper");
  tasks::Episode train_episode(task), eval_episode(task);
  EpisodeEnv<tasks::Episode> env(train_episode), eval_env(eval_episode);
  SacOnlineTrainer trainer(small_config(0), env);
  const EvalResult before = evaluate_policy(trainer.learner(), eval_env, 5, 0);
  for (int i = 0; i < 3000; ++i) trainer.step();
  const EvalResult after = evaluate_policy(trainer.learner(), eval_env, 5, 0);
  std::printf("[ hopper   ] untrained %.1f  after 3000 steps %.1f +- %.1f\n", before.return_mean, after.return_mean,
              after.return_std);
  EXPECT_GT(after.return_mean, 3 * 18.8);  // random hopper: 18.8 (common/tasks/README.md)
  EXPECT_GT(after.return_mean, 2 * before.return_mean);
  EXPECT_EQ(trainer.env_steps(), 3000);
  EXPECT_EQ(trainer.learner().total_steps(), 3000 - 200 + 1);  // one update per step from update_after
}

// ---- Checkpoints ----------------------------------------------------------------------------

// Runs `total` steps uninterrupted and, separately, `split` steps + save + load into a new
// trainer (new environment) + the rest; the two final checkpoints must be identical bytes.
void expect_bit_exact_resume(SacOnlineConfig config, int split, int total, bool expect_mid_episode) {
  auto task = tasks::Task::make("hopper");
  const std::string straight = temp_path("straight.ckpt"), cut = temp_path("cut.ckpt"),
                    resumed = temp_path("resumed.ckpt");
  {
    tasks::Episode episode(task);
    EpisodeEnv<tasks::Episode> env(episode);
    SacOnlineTrainer trainer(config, env);
    for (int i = 0; i < total; ++i) trainer.step();
    trainer.save(straight);
  }
  {
    tasks::Episode episode(task);
    EpisodeEnv<tasks::Episode> env(episode);
    SacOnlineTrainer trainer(config, env);
    for (int i = 0; i < split; ++i) trainer.step();
    if (expect_mid_episode) {
      ASSERT_TRUE(trainer.in_episode());
      ASSERT_GT(trainer.episode_steps(), 1);  // the resume must replay a partial episode
    }
    trainer.save(cut);
  }
  {
    tasks::Episode episode(task);
    EpisodeEnv<tasks::Episode> env(episode);
    SacOnlineTrainer trainer(config, env);
    trainer.load(cut);
    EXPECT_EQ(trainer.env_steps(), split);
    for (int i = split; i < total; ++i) trainer.step();
    trainer.save(resumed);
  }
  const auto a = file_bytes(straight), b = file_bytes(resumed);
  EXPECT_GT(a.size(), 1000u);
  EXPECT_TRUE(a == b) << "resumed run differs from the uninterrupted one";
  fs::remove(straight);
  fs::remove(cut);
  fs::remove(resumed);
}

TEST(SacOnline, ResumeMidEpisodeIsBitIdentical) {
  // Split after the switch to policy actions and the first updates, inside an episode.
  expect_bit_exact_resume(small_config(5), 617, 900, true);
}

TEST(SacOnline, ResumeWithWrappedReplayIsBitIdentical) {
  SacOnlineConfig config = small_config(6);
  config.replay_capacity = 257;  // wraps several times in 900 steps
  config.start_steps = 100;
  config.update_after = 64;
  expect_bit_exact_resume(config, 611, 900, false);
}

TEST(SacOnline, DamagedCheckpointIsAClearError) {
  auto task = tasks::Task::make("hopper");
  tasks::Episode episode(task);
  EpisodeEnv<tasks::Episode> env(episode);
  SacOnlineTrainer trainer(small_config(7), env);
  for (int i = 0; i < 300; ++i) trainer.step();
  const std::string path = temp_path("damaged.ckpt");
  trainer.save(path);
  const auto bytes = file_bytes(path);

  SacOnlineTrainer fresh(small_config(7), env);
  write_bytes(path, std::vector<char>(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(bytes.size() / 2)));
  try {
    fresh.load(path);
    ADD_FAILURE() << "a truncated checkpoint was accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }

  auto flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  write_bytes(path, flipped);
  try {
    fresh.load(path);
    ADD_FAILURE() << "a corrupt checkpoint was accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
  }

  // A checkpoint of another run (other seed) is refused, naming the setting.
  write_bytes(path, bytes);
  SacOnlineTrainer other_seed(small_config(8), env);
  try {
    other_seed.load(path);
    ADD_FAILURE() << "a checkpoint of another seed was accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("trainer.seed"), std::string::npos) << e.what();
  }
  fs::remove(path);
}

// ---- Policy files ------------------------------------------------------------------------------

TEST(SacOnline, PolicyFileGivesBackTheActor) {
  auto task = tasks::Task::make("hopper");
  tasks::Episode episode(task);
  EpisodeEnv<tasks::Episode> env(episode);
  SacOnlineTrainer trainer(small_config(9), env);
  for (int i = 0; i < 400; ++i) trainer.step();
  const std::string path = temp_path("actor.ckpt");
  save_policy_file(path, trainer.learner(), {400, 123.5, 4.25, 10});
  const LoadedPolicy loaded = load_policy_file(path, 11, 3, {64, 64});
  EXPECT_EQ(loaded.info.env_steps, 400);
  EXPECT_EQ(loaded.info.eval_episodes, 10);
  EXPECT_DOUBLE_EQ(loaded.info.eval_return_mean, 123.5);
  EXPECT_DOUBLE_EQ(loaded.info.eval_return_std, 4.25);
  // The full stochastic policy comes back exactly.
  EXPECT_TRUE(loaded.policy_params.values() == trainer.learner().policy_params().values());

  // The deterministic actor (what hipode-collect runs) acts as the learner does.
  Rng rng(1);
  Matrix obs(11, 16), expected, got_policy;
  rng.fill_normal(obs);
  trainer.learner().act(obs, expected);
  ActorWorkspace ws;
  const Matrix& got = loaded.actor.forward(loaded.actor_params, ws, obs);
  EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), 1e-6f);
  TanhGaussianWorkspace pws;
  loaded.policy.deterministic_action(loaded.policy_params, pws, obs, got_policy);
  EXPECT_TRUE(got_policy == expected);

  // Wrong hidden sizes are a clear error naming the tensor.
  try {
    load_policy_file(path, 11, 3, {256, 256});
    ADD_FAILURE() << "a policy file was read with the wrong layer sizes";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("actor.l0.weight"), std::string::npos) << e.what();
  }
  fs::remove(path);
}

}  // namespace
}  // namespace hipode::nn
