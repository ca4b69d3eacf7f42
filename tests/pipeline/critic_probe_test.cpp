// learn::probe_critic (hipode-critic-probe) on a run folder written here: a TD3+BC learner trained a
// few steps with a normalizer of its own, saved as hipode-learn saves it; the probe must value the
// rows as the learner itself does, and name what is wrong with a folder or a file.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "actors/rollout.hpp"
#include "data/d4rl_hdf5.hpp"
#include "learn/critic_probe.hpp"
#include "nn/checkpoint.hpp"
#include "nn/learners/td3_bc.hpp"
#include "nn/rng.hpp"
#include "tasks/task.hpp"
#include "support/process.hpp"
#include "support/stages.hpp"

using namespace hipode;
namespace fs = std::filesystem;

namespace {

constexpr int kObs = 3, kAct = 2;

data::Dataset random_rows(std::size_t n, int obs_dim, nn::Rng& rng) {
  data::Dataset d(data::DatasetShape{std::size_t(obs_dim), std::size_t(kAct), 0, 0});
  const auto dim = static_cast<std::size_t>(obs_dim);
  std::vector<float> o(dim), a(kAct), next(dim);
  for (std::size_t i = 0; i < n; ++i) {
    for (auto& x : o) x = 5.0f + 2.0f * rng.normal();
    for (auto& x : a) x = rng.uniform(-1.0f, 1.0f);
    for (auto& x : next) x = 5.0f + 2.0f * rng.normal();
    d.append({o, a, rng.normal(), false, false, next, {}, {}});
  }
  return d;
}

// A TD3+BC run folder on `rows` (their dimensions; random rows of 3 and 2 if empty) of `task`.
struct RunFolder {
  fs::path dir;
  std::string real_file, task;
  int obs_dim, act_dim;
  nn::Td3BcConfig config;
  nn::Td3Bc learner;

  RunFolder(const fs::path& d, nn::Rng& rng, data::Dataset rows = {}, std::string task_name = "hopper")
      : dir(d),
        task(std::move(task_name)),
        obs_dim(rows.size() ? int(rows.shape.observation_dim) : kObs),
        act_dim(rows.size() ? int(rows.shape.action_dim) : kAct),
        config(small_config()),
        learner(config, obs_dim, act_dim, normalizer(obs_dim)) {
    fs::create_directories(dir);
    real_file = (dir / "real.hdf5").string();
    data::write_d4rl(real_file, rows.size() ? rows : random_rows(200, kObs, rng));
    nn::Batch b;  // a few steps, so the critic is not its initialization
    b.obs.resize(obs_dim, 64);
    b.actions.resize(act_dim, 64);
    b.next_obs.resize(obs_dim, 64);
    b.rewards.resize(64);
    b.terminals.setZero(64);
    for (int step = 0; step < 5; ++step) {
      rng.fill_normal(b.obs);
      rng.fill_normal(b.next_obs);
      rng.fill_normal(b.rewards);
      b.actions = b.actions.setRandom().cwiseMax(-1.0f).cwiseMin(1.0f);
      learner.train_step(b);
    }
    nn::CheckpointWriter writer;  // as hipode-learn's training run writes it
    writer.add_int("run.step", 5);
    learner.save_to(writer, "learner.");
    writer.write((dir / "checkpoint.ckpt").string());
    write_config("td3bc");
  }
  static nn::Td3BcConfig small_config() {
    nn::Td3BcConfig c;
    c.actor_hidden = c.critic_hidden = {16, 16};
    c.seed = 3;
    return c;
  }
  // Its own, so a probe that did not load the checkpoint's would value the rows otherwise.
  static nn::StateNormalizer normalizer(int obs_dim) {
    nn::StateNormalizer n = nn::StateNormalizer::identity(obs_dim);
    for (int i = 0; i < obs_dim; ++i) {
      n.mean(i) = 4.0f + float(i % 3);
      n.std(i) = 1.0f + float(i % 2);
    }
    return n;
  }
  void write_config(const std::string& algo) const {
    const nlohmann::json c{{"algo", algo},         {"task", task},          {"steps", 5},
                           {"obs_dim", obs_dim},   {"action_dim", act_dim}, {"real_file", real_file},
                           {"algorithm_config", {{"actor_hidden", {16, 16}}, {"critic_hidden", {16, 16}}, {"max_action", 1.0}}}};
    std::ofstream(dir / "config.json") << c.dump(1);
  }
};

std::string error_of(const fs::path& run, const learn::CriticProbeOptions& options = {}) {
  try {
    learn::probe_critic(run, options);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(CriticProbe, ValuesEvenlySpacedRowsAsTheLearnerItselfDoes) {
  nn::Rng rng(11);
  RunFolder run(hipode::testing::make_log_dir(hipode::testing::test_name()), rng);
  learn::CriticProbeOptions options;
  options.max_rows = 50;
  const learn::CriticProbeReport report = learn::probe_critic(run.dir, options);
  EXPECT_EQ(report.algo, "td3bc");
  EXPECT_EQ(report.step, 5);
  ASSERT_EQ(report.files.size(), 1u) << "the run's real file";
  EXPECT_EQ(report.files[0].file, run.real_file);
  EXPECT_EQ(report.files[0].rows, 50u);
  // Rows 0, 4, 8, ... of 200, valued by the learner that wrote the checkpoint.
  const data::Dataset d = data::read_d4rl(run.real_file);
  nn::Matrix obs(kObs, 50), actions(kAct, 50), pi, q;
  for (int k = 0; k < 50; ++k) {
    for (int i = 0; i < kObs; ++i) obs(i, k) = d.observations[std::size_t(4 * k * kObs + i)];
    for (int i = 0; i < kAct; ++i) actions(i, k) = d.actions[std::size_t(4 * k * kAct + i)];
  }
  run.learner.q_values(obs, actions, q);
  const double q_data = q.row(0).cast<double>().sum() / 50;
  run.learner.act(obs, pi);
  run.learner.q_values(obs, pi, q);
  const double q_policy = q.row(0).cast<double>().sum() / 50;
  EXPECT_DOUBLE_EQ(report.files[0].q_data_action, q_data);
  EXPECT_DOUBLE_EQ(report.files[0].q_policy_action, q_policy);
  EXPECT_NE(q_data, q_policy);
  // Without the run's normalizer (the checkpoint's), the same critic values the rows otherwise.
  nn::Td3Bc plain(RunFolder::small_config(), kObs, kAct, nn::StateNormalizer::identity(kObs));
  plain.load_from(nn::CheckpointReader((run.dir / "checkpoint.ckpt").string()), "learner.");
  EXPECT_EQ(plain.normalizer().mean, RunFolder::normalizer(kObs).mean) << "the normalizer is in the checkpoint";
  const nlohmann::json j = report.to_json();
  EXPECT_EQ(j["files"][0]["rows"], 50);
  EXPECT_EQ(j["step"], 5);
}

TEST(CriticProbe, NamesWhatIsWrongWithTheFolderOrAFile) {
  nn::Rng rng(12);
  RunFolder run(hipode::testing::make_log_dir(hipode::testing::test_name()), rng);
  // A file of other dimensions, named.
  const std::string wide = (run.dir / "wide.hdf5").string();
  data::write_d4rl(wide, random_rows(10, kObs + 1, rng));
  learn::CriticProbeOptions options;
  options.files = {wide};
  EXPECT_NE(error_of(run.dir, options).find("wide.hdf5: key 'observations' has 4 columns, expected 3"), std::string::npos)
      << error_of(run.dir, options);
  // Another algorithm's folder.
  run.write_config("iql");
  EXPECT_NE(error_of(run.dir).find("config.json: algorithm 'iql'; the probe reads TD3+BC critics only"), std::string::npos)
      << error_of(run.dir);
  // No checkpoint yet.
  run.write_config("td3bc");
  fs::remove(run.dir / "checkpoint.ckpt");
  EXPECT_NE(error_of(run.dir).find("checkpoint.ckpt: missing"), std::string::npos) << error_of(run.dir);
  // A field of another type than hipode-learn writes.
  std::ofstream(run.dir / "config.json") << R"({"algo": "td3bc", "obs_dim": "three", "action_dim": 2})";
  EXPECT_NE(error_of(run.dir).find("config.json: [json.exception.type_error"), std::string::npos) << error_of(run.dir);
  // Not a run folder at all.
  EXPECT_NE(error_of(run.dir / "nowhere").find("config.json: cannot read it"), std::string::npos);
}

// --true-states: the true return of the run's actor from the file's states, rolled out in the task,
// beside Q1(s, pi(s)); what it says is what the learner and the task say themselves.
TEST(CriticProbe, SetsTheTrueReturnBesideTheCriticsValue) {
  nn::Rng rng(13);
  const auto task = tasks::Task::make("hopper");
  RunFolder run(hipode::testing::make_log_dir(hipode::testing::test_name()), rng,
                actors::record_random_rows(task, 300, 7, false));
  learn::CriticProbeOptions options;
  options.max_rows = 10;
  options.true_states = 6;
  options.horizon = 25;
  const learn::CriticProbeReport report = learn::probe_critic(run.dir, options);
  ASSERT_TRUE(report.truth);
  const learn::CriticTruth& t = *report.truth;
  EXPECT_EQ(t.states + t.unstable, 6u);
  EXPECT_EQ(t.horizon, 25);
  EXPECT_DOUBLE_EQ(t.discount, double(nn::Td3BcConfig{}.discount));
  // Rows 0, 50, ..., 250, rolled out here under the same actor.
  const data::Dataset d = data::read_d4rl(run.real_file);
  tasks::Episode episode(task);
  nn::Matrix obs(run.obs_dim, 1), action, q;
  const actors::Policy policy = [&](std::span<const double> o, std::span<double> a) {
    for (int i = 0; i < run.obs_dim; ++i) obs(i, 0) = float(o[std::size_t(i)]);
    run.learner.act(obs, action);
    for (int i = 0; i < run.act_dim; ++i) a[std::size_t(i)] = action(i, 0);
  };
  double sum_g = 0, sum_q = 0;
  std::size_t n = 0;
  for (std::size_t row = 0; row < 300; row += 50) {
    const auto g = actors::true_return(episode, policy, d.observation(row), 25, t.discount);
    if (!g) continue;
    for (int i = 0; i < run.obs_dim; ++i) obs(i, 0) = d.observation(row)[std::size_t(i)];
    run.learner.act(obs, action);
    run.learner.q_values(obs, action, q);
    sum_g += *g;
    sum_q += q(0, 0);
    ++n;
  }
  ASSERT_EQ(n, t.states);
  EXPECT_DOUBLE_EQ(t.true_return, sum_g / double(n));
  EXPECT_DOUBLE_EQ(t.q_policy_action, sum_q / double(n));
  EXPECT_NEAR(t.error, t.q_policy_action - t.true_return, 1e-9 * std::abs(t.true_return));
  // With TD3's target smoothing noise on every action but the first, another return, and the
  // first action (pi(s), as Q1(s, pi(s)) takes it) is the same.
  EXPECT_NE(t.smoothed_return, t.true_return);
  EXPECT_NEAR(t.smoothed_error, t.q_policy_action - t.smoothed_return, 1e-9 * std::abs(t.smoothed_return));
  EXPECT_GT(t.true_return, 0) << "hopper pays 1 a step for staying healthy";
  EXPECT_TRUE(report.to_json()["truth"].contains("smoothed_error_standard_error"));
  EXPECT_EQ(learn::probe_critic(run.dir, options).truth->smoothed_return, t.smoothed_return) << "the noise is seeded";
  // A run whose dimensions are not its task's.
  RunFolder wrong(run.dir / "wrong", rng, {}, "hopper");
  options.files = {};
  try {
    learn::probe_critic(wrong.dir, options);
    ADD_FAILURE() << "a 3-dimensional run on hopper was probed";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("task hopper has other dimensions than the run (3, 2)"), std::string::npos)
        << e.what();
  }
}
