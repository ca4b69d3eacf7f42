// learn::probe_critic (hipode-critic-probe) on a run folder written here: a TD3+BC learner trained a
// few steps with a normalizer of its own, saved as hipode-learn saves it; the probe must value the
// rows as the learner itself does, and name what is wrong with a folder or a file.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "data/d4rl_hdf5.hpp"
#include "learn/critic_probe.hpp"
#include "nn/checkpoint.hpp"
#include "nn/learners/td3_bc.hpp"
#include "nn/rng.hpp"
#include "support/process.hpp"
#include "support/stages.hpp"

using namespace hipode;
namespace fs = std::filesystem;

namespace {

constexpr int kObs = 3, kAct = 2;

data::Dataset random_rows(std::size_t n, int obs_dim, nn::Rng& rng) {
  data::Dataset d(data::DatasetShape{std::size_t(obs_dim), kAct, 0, 0});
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

struct RunFolder {
  fs::path dir;
  std::string real_file;
  nn::Td3BcConfig config;
  nn::Td3Bc learner;

  RunFolder(const fs::path& d, nn::Rng& rng)
      : dir(d), config(small_config()), learner(config, kObs, kAct, normalizer()) {
    fs::create_directories(dir);
    real_file = (dir / "real.hdf5").string();
    data::write_d4rl(real_file, random_rows(200, kObs, rng));
    nn::Batch b;  // a few steps, so the critic is not its initialization
    b.obs.resize(kObs, 64);
    b.actions.resize(kAct, 64);
    b.next_obs.resize(kObs, 64);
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
  static nn::StateNormalizer normalizer() {
    nn::StateNormalizer n = nn::StateNormalizer::identity(kObs);
    n.mean << 5.0f, 4.0f, 6.0f;
    n.std << 2.0f, 1.0f, 3.0f;
    return n;
  }
  void write_config(const std::string& algo) const {
    const nlohmann::json c{{"algo", algo},      {"task", "hopper"},   {"steps", 5},
                           {"obs_dim", kObs},   {"action_dim", kAct}, {"real_file", real_file},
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
  EXPECT_EQ(plain.normalizer().mean, RunFolder::normalizer().mean) << "the normalizer is in the checkpoint";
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
  // Not a run folder at all.
  EXPECT_NE(error_of(run.dir / "nowhere").find("config.json: cannot read it"), std::string::npos);
}
