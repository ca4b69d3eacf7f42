// The value check (augmenters/fidelity/value_check.*): Spearman on hand cases, a true return that
// is the simulator's discounted rewards stepped by hand, one state's report recomputed from a twin
// augmenter, the figures' invariants, and hipode-value-check as a process on a run folder written
// here (its JSON, and its errors by name).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numeric>

#include "data/d4rl_hdf5.hpp"
#include "fidelity/fidelity.hpp"
#include "fidelity/value_check.hpp"
#include "nn/learners/td3_bc.hpp"
#include "streaming/dataset_stream.hpp"
#include "streaming/transition_rows.hpp"
#include "support/process.hpp"
#include "support/stages.hpp"

namespace hipode::fidelity {
namespace {

using namespace std::chrono_literals;

TEST(ValueCheck, SpearmanOnHandCases) {
  EXPECT_DOUBLE_EQ(spearman({1, 2, 3}, {10, 20, 30}), 1.0);
  EXPECT_DOUBLE_EQ(spearman({1, 2, 3}, {3, 2, 1}), -1.0);
  EXPECT_DOUBLE_EQ(spearman({1, 5, 100}, {-4, 0, 0.5}), 1.0);  // ranks, not values
  // Ties share their average rank: x ranks 1, 2.5, 2.5, 4; y ranks 1, 3, 2, 4; r = 4.5 / sqrt(4.5 * 5).
  EXPECT_NEAR(spearman({1, 2, 2, 3}, {1, 3, 2, 4}), 4.5 / std::sqrt(22.5), 1e-15);
  EXPECT_TRUE(std::isnan(spearman({1, 1, 1}, {1, 2, 3})));
  EXPECT_TRUE(std::isnan(spearman({1}, {2})));
  EXPECT_THROW(spearman({1, 2}, {1}), std::invalid_argument);
}

actors::Policy constant_policy(double value) {
  return [value](std::span<const double>, std::span<double> action) {
    for (double& a : action) a = value;
  };
}

TEST(ValueCheck, TrueReturnIsTheSimulatorsDiscountedRewards) {
  const auto task = tasks::Task::make("hopper");
  const data::Dataset d = testing::random_hopper(300, 4, false);
  const auto policy = constant_policy(0.3);
  const auto obs = d.observation(120);
  // By hand: the state of s, three steps of the constant action, rewards discounted by 0.5.
  tasks::Episode by_hand(task);
  by_hand.reset(9);
  std::vector<double> qpos(6), qvel(6);
  tasks::state_from_observation(obs, qpos, qvel);
  by_hand.set_state(qpos, qvel);
  const std::vector<double> action(3, 0.3);
  double expected = 0, weight = 1;
  for (int t = 0; t < 3; ++t) {
    const tasks::StepResult step = by_hand.step(std::span<const double>(action));
    expected += weight * step.reward;
    weight *= 0.5;
    ASSERT_FALSE(step.terminated);
  }
  tasks::Episode episode(task);
  const std::optional<double> g = actors::true_return(episode, policy, obs, 3, 0.5);
  ASSERT_TRUE(g.has_value());
  EXPECT_EQ(*g, expected);
  // Another rollout in between changes nothing (each starts from a reset).
  ASSERT_TRUE(actors::true_return(episode, policy, d.observation(7), 50, 0.99).has_value());
  EXPECT_EQ(actors::true_return(episode, policy, obs, 3, 0.5), g);
  // A state the health rule calls terminal (hopper's height below 0.7) is worth 0.
  std::vector<float> fallen(obs.begin(), obs.end());
  fallen[0] = 0.3f;
  EXPECT_EQ(actors::true_return(episode, policy, fallen, 10, 0.99), 0.0);
}

augment::HipodeConfig tiny_config() {
  augment::HipodeConfig c;
  c.cvae_hidden = {32, 32};
  c.value_hidden = {32, 32};
  c.inverse_hidden = {32, 32};
  c.forward_hidden = {32, 32};
  c.reward_hidden = {32, 32};
  c.forward_members = 2;
  c.batch_size = 64;
  c.train_steps = 150;
  c.candidates = 6;
  c.seed = 5;
  return c;
}

nn::TransitionDataset rows_of(const data::Dataset& file) {
  nn::TransitionDataset out;
  streaming::append_rows(file, streaming::plan_shard(file, 0, 1), out);
  return out;
}

augment::Augmenter trained(const nn::TransitionDataset& data) {
  augment::Augmenter a(tiny_config(), data);
  while (!a.trained()) a.train_step();
  return a;
}

TEST(ValueCheck, OneStatesFiguresRecomputedFromATwinAugmenter) {
  const auto task = tasks::Task::make("hopper");
  const nn::TransitionDataset data = rows_of(testing::random_hopper(1500, 6, false));
  const auto policy = constant_policy(-0.2);
  ValueCheckConfig config;
  config.states = 1;  // row 0
  config.candidates = 6;
  config.horizon = 20;
  config.resamples = 200;
  augment::Augmenter checked = trained(data), twin = trained(data);
  const ValueCheckReport r = check_values(checked, task, policy, config);
  ASSERT_EQ(r.states, 1u);

  const nn::Matrix s = Eigen::Map<const nn::Matrix>(data.obs.data(), 11, 1);
  const nn::Matrix s_next = Eigen::Map<const nn::Matrix>(data.next_obs.data(), 11, 1);
  const nn::Matrix cand = twin.propose(s, 6);
  const nn::RowVector v = twin.value(cand);
  tasks::Episode episode(task);
  std::vector<double> g(6);
  for (int k = 0; k < 6; ++k) g[k] = actors::true_return(episode, policy, {cand.col(k).data(), 11}, 20, 0.99).value();
  Eigen::Index selected = 0;
  v.maxCoeff(&selected);
  const double g_mean = std::accumulate(g.begin(), g.end(), 0.0) / 6, v_mean = v.cast<double>().mean();
  const double best = *std::max_element(g.begin(), g.end());
  EXPECT_DOUBLE_EQ(r.true_gain.estimate, g[selected] - g_mean);
  EXPECT_DOUBLE_EQ(r.best_gain.estimate, best - g_mean);
  EXPECT_NEAR(r.learned_gain.estimate, double(v(selected)) - v_mean, 1e-6);
  EXPECT_EQ(r.argmax_is_best, g[selected] == best ? 1.0 : 0.0);
  EXPECT_DOUBLE_EQ(r.rank_correlation.estimate, spearman(std::vector<double>(v.data(), v.data() + 6), g));
  EXPECT_DOUBLE_EQ(r.true_mean_real_next, actors::true_return(episode, policy, {s_next.data(), 11}, 20, 0.99).value());
  EXPECT_DOUBLE_EQ(r.true_mean_selected, g[selected]);

  // Over many states, what holds whatever the models: a perfect ranking earns at least what argmax
  // V earns, argmax V promises at least the mean, and every state is accounted for.
  config.states = 40;
  const ValueCheckReport many = check_values(checked, task, policy, config);
  EXPECT_EQ(many.states + many.unstable_states, 40u);
  EXPECT_GE(many.best_gain.estimate, many.true_gain.estimate);
  EXPECT_GE(many.learned_gain.estimate, 0.0);
  EXPECT_GE(many.argmax_is_best, 0.0);
  EXPECT_LE(many.argmax_is_best, 1.0);
  EXPECT_LE(many.rank_states, many.states);
  EXPECT_LE(many.true_gain.low, many.true_gain.estimate);
  EXPECT_GE(many.true_gain.high, many.true_gain.estimate);
  EXPECT_THROW(check_values(checked, tasks::Task::make("walker2d"), policy, config), std::invalid_argument);

  // The noise floor: copies of the data's s' a millionth of a std apart end nearly alike; half a
  // std apart they do not. Off, it is not measured.
  config.noise_floor = 1e-6;
  const ValueCheckReport hair = check_values(checked, task, policy, config);
  config.noise_floor = 0.5;
  const ValueCheckReport wide = check_values(checked, task, policy, config);
  std::printf("[ value check ] G spread over copies: %.3g at 1e-6 std, %.3g at 0.5 std; over candidates %.3g\n",
              hair.floor_spread, wide.floor_spread, hair.candidate_spread);
  EXPECT_GE(hair.floor_spread, 0.0);
  EXPECT_LT(hair.floor_spread * 100, wide.floor_spread);
  EXPECT_GE(wide.floor_best_gain.estimate, 0.0);
  // Smoothing: G as the mean over the state and copies a hair away is nearly the one rollout's G
  // (the data's s' does not depend on the augmenter's draws), but not the same number.
  config.noise_floor = 1e-6;
  config.smoothing = 4;
  const ValueCheckReport smoothed = check_values(checked, task, policy, config);
  EXPECT_EQ(smoothed.smoothing, 4);
  EXPECT_NEAR(smoothed.true_mean_real_next, hair.true_mean_real_next, 1e-4 * std::abs(hair.true_mean_real_next));
  EXPECT_NE(smoothed.true_mean_real_next, hair.true_mean_real_next);
  config.noise_floor = 0;
  EXPECT_THROW(check_values(checked, task, policy, config), std::invalid_argument) << "smoothing nudges by the floor";
  config.smoothing = 1;
  // Off, on a twin at the RNG state `many` had (one 1-state call before): the same candidates and
  // figures, so the floor draws from a generator of its own.
  augment::Augmenter twin_again = trained(data);
  config.states = 1;
  check_values(twin_again, task, policy, config);
  config.states = 40;
  config.noise_floor = 0;
  const ValueCheckReport off = check_values(twin_again, task, policy, config);
  EXPECT_TRUE(std::isnan(off.floor_spread));
  EXPECT_TRUE(std::isnan(off.floor_best_gain.estimate));
  EXPECT_EQ(off.true_gain.estimate, many.true_gain.estimate);
  EXPECT_EQ(off.rank_correlation.estimate, many.rank_correlation.estimate);
}

TEST(ValueCheckProcess, JsonReportOfARunFolderAndErrorsByName) {
  using testing::bin;
  using testing::operator+;
  const std::string logs = testing::make_log_dir(testing::test_name());
  const std::string file = logs + "/hopper-random.hdf5";
  const data::Dataset d = testing::random_hopper(1500, 8, false);
  data::write_d4rl(file, d);
  // A run folder as hipode-augment leaves it: config.json and augmenter.ckpt.
  const std::string run = logs + "/run";
  std::filesystem::create_directories(run);
  augment::Augmenter a = trained(rows_of(d));
  a.save(run + "/augmenter.ckpt");
  const nlohmann::json cfg{{"config", augment::config_json(tiny_config())}, {"input", file}, {"shard", 0},
                           {"shards", 1}, {"task", "hopper"}};
  std::ofstream(run + "/config.json") << cfg.dump(2);
  // The yardstick: a TD3+BC checkpoint (untrained: any fixed policy will do here).
  nn::Td3BcConfig td3;
  td3.actor_hidden = {32, 32};
  td3.critic_hidden = {32, 32};
  nn::Td3Bc(td3, 11, 3, nn::StateNormalizer::identity(11)).save(logs + "/policy.ckpt");
  const std::vector<std::string> base{"--run", run, "--policy", logs + "/policy.ckpt", "--actor-hidden", "32,32"};
  {
    testing::Process p(bin("hipode-value-check"), base + std::vector<std::string>{"--states", "12", "--horizon", "15",
                                                                                  "--json"},
                       logs, "json");
    testing::DumpOnFailure dump{&p};
    ASSERT_EQ(p.wait(60s), 0);
    const std::string out = p.stdout_text();
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << "the JSON object is all of stdout";
    const nlohmann::json j = nlohmann::json::parse(out);
    EXPECT_EQ(j["task"], "hopper");
    EXPECT_EQ(j["command"].size(), 1 + base.size() + 5);  // the program and every argument
    EXPECT_EQ(j["candidates"], 6);  // the run's K
    EXPECT_EQ(j["horizon"], 15);
    EXPECT_NEAR(j["discount"].get<double>(), 0.99, 1e-6);  // the run's V discount
    EXPECT_EQ(j["states"].get<int>() + j["unstable_states"].get<int>(), 12);
    EXPECT_GE(j["within_state"]["best_gain"]["mean"].get<double>(), j["within_state"]["true_gain"]["mean"].get<double>());
    EXPECT_EQ(j["within_state"]["true_gain"]["ci95"].size(), 2u);
    EXPECT_DOUBLE_EQ(j["noise_floor"]["scale"].get<double>(), 0.001);
    EXPECT_GE(j["noise_floor"]["spread"].get<double>(), 0.0);
  }
  {
    testing::Process p(bin("hipode-value-check"), base + std::vector<std::string>{"--states", "3"}, logs, "table");
    ASSERT_EQ(p.wait(60s), 0);
    EXPECT_NE(p.stdout_text().find("argmax V is the candidate of highest G"), std::string::npos) << p.stdout_text();
  }
  {
    testing::Process p(bin("hipode-value-check"), {"--help"}, logs, "help");
    EXPECT_EQ(p.wait(20s), 0);
    for (const char* option : {"--run", "--policy", "--data", "--states", "--horizon", "--json"})
      EXPECT_NE(p.stdout_text().find(option), std::string::npos) << option;
  }
  {
    // Other data than the run's: the checkpoint refuses it, and the message says what to check.
    const std::string other = logs + "/other.hdf5";
    data::write_d4rl(other, testing::random_hopper(1500, 9, false));
    testing::Process p(bin("hipode-value-check"), base + std::vector<std::string>{"--data", other}, logs, "other-data");
    EXPECT_EQ(p.wait(60s), 2);
    EXPECT_NE(p.stderr_text().find("is --data the run's input"), std::string::npos) << p.stderr_text();
  }
  // A run folder whose config.json is changed by `edit` is refused, the message saying `expected`.
  auto refused_run = [&](const std::string& name, const std::function<void(nlohmann::json&)>& edit,
                         const std::string& expected) {
    nlohmann::json changed = cfg;
    edit(changed);
    const std::string folder = logs + "/" + name;
    std::filesystem::create_directories(folder);
    std::ofstream(folder + "/config.json") << changed.dump();
    testing::Process p(bin("hipode-value-check"), {"--run", folder, "--policy", logs + "/policy.ckpt"}, logs, name);
    EXPECT_EQ(p.wait(60s), 2);
    EXPECT_NE(p.stderr_text().find(expected), std::string::npos) << p.stderr_text();
  };
  refused_run("repeat-run", [](nlohmann::json& j) { j["config"]["method"] = "repeat"; },
              "method repeat; only method hipode");
  refused_run("broken-run", [](nlohmann::json& j) { j["config"].erase("prior_clip"); }, "no key 'prior_clip'");
}

}  // namespace
}  // namespace hipode::fidelity
