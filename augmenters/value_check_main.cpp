// hipode-value-check: does a trained HIPODE augmenter's value net rank its candidate next states by
// their true value? Loads an augment run folder (config.json, augmenter.ckpt) on its real data,
// draws K CVAE candidates for evenly spaced dataset states, rolls each out in MuJoCo under a fixed
// policy and compares the true discounted return with the learned V (fidelity/value_check.hpp;
// augmenters/README.md, "Value check"). Prints a table, or with --json one JSON object on stdout.
// Exit code: 0 measured; 2 error (missing or mismatched run folder, data, policy).
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <iostream>

#include "actors/policies.hpp"
#include "data/d4rl_hdf5.hpp"
#include "fidelity/value_check.hpp"
#include "hipode/task_model.hpp"
#include "runtime/build_stamp.hpp"
#include "runtime/process_setup.hpp"
#include "streaming/dataset_stream.hpp"
#include "streaming/transition_rows.hpp"

using namespace hipode;
namespace fs = std::filesystem;

namespace {

void print_table(const std::string& run, const std::string& policy, const fidelity::ValueCheckReport& r) {
  auto interval = [](const char* name, const stats::Interval& i) {
    fmt::print("{:<58}{:>10.4g}  [{:.4g}, {:.4g}]\n", name, i.estimate, i.low, i.high);
  };
  auto line = [](const char* name, double x) { fmt::print("{:<58}{:>10.4g}\n", name, x); };
  fmt::print("{}: V against the true return of policy {} ({} steps, discount {:.4g}, G the mean of {} rollouts)\n",
             run, policy, r.horizon, r.discount, r.smoothing);
  fmt::print("{} states measured ({} skipped: unstable in MuJoCo), {} candidates each\n", r.states, r.unstable_states,
             r.candidates);
  fmt::print("within one state's candidates{:>39}  95% CI over states\n", "mean");
  interval("  rank correlation of V and G (Spearman)", r.rank_correlation);
  fmt::print("{:<58}{:>10.4g}  (chance {:.4g})\n", "  argmax V is the candidate of highest G", r.argmax_is_best,
             1.0 / r.candidates);
  interval("  true gain of argmax V: G(argmax V) - mean G", r.true_gain);
  interval("  a perfect ranking's gain: max G - mean G", r.best_gain);
  interval("  learned gain: V(argmax V) - mean V", r.learned_gain);
  line("  spread of G (std over the candidates)", r.candidate_spread);
  fmt::print("noise floor: the data's s' nudged by {:.3g} std, {} copies\n", r.noise_floor, r.candidates);
  line("  spread of G (std over the copies)", r.floor_spread);
  interval("  a perfect ranking's gain among the copies", r.floor_best_gain);
  fmt::print("across states\n");
  line("  rank correlation of V and G on the data's own s'", r.rank_correlation_real_next);
  line("  mean G: the data's s'", r.true_mean_real_next);
  line("  mean G: the candidates", r.true_mean_candidates);
  line("  mean G: argmax V", r.true_mean_selected);
  line("  candidates the health rule calls terminal", r.unhealthy_candidates);
  fmt::print("{:.1f} s\n", r.seconds);
}

}  // namespace

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{
      "Does a trained HIPODE augmenter's value net rank its candidate next states by their true value? For\n"
      "evenly spaced states of the run's data it draws K CVAE candidates (as generation does), sets each as\n"
      "MuJoCo's state, rolls it out under --policy for --horizon steps and compares the discounted true\n"
      "return G with the learned V: the within-state rank correlation, how often argmax V is argmax G, and\n"
      "the true return argmax V earns over a random candidate (NoV) beside what V promises. See\n"
      "augmenters/README.md, \"Value check\"."};
  app.set_version_flag("--version", hipode::runtime::version_text("hipode-value-check"));
  std::string run_dir, data_file, policy_file;
  std::vector<int> actor_hidden = {256, 256};
  fidelity::ValueCheckConfig config;
  int candidates = 0;
  double discount = 0;
  bool json = false;
  app.add_option("--run", run_dir, "a hipode-augment run folder (config.json, augmenter.ckpt) of method hipode")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--data", data_file, "the run's real data (default: config.json's input, from the working directory)");
  app.add_option("--policy", policy_file, "the yardstick policy: a TD3+BC policy.ckpt of hipode-learn on the same task")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--actor-hidden", actor_hidden, "the policy's hidden layer sizes")->delimiter(',')->capture_default_str();
  app.add_option("--states", config.states, "dataset states, evenly spaced")->capture_default_str();
  app.add_option("--candidates", candidates, "K per state (default: the run's)");
  app.add_option("--horizon", config.horizon, "steps of each true rollout")->capture_default_str();
  app.add_option("--discount", discount, "discount of the true return (default: the run's V discount)");
  app.add_option("--noise-floor", config.noise_floor,
                 "also roll out K copies of the data's s' nudged by N(0, (this x std)^2): how much G differs between "
                 "states this close (chaos); 0: skip")
      ->capture_default_str();
  app.add_option("--smoothing", config.smoothing,
                 "G of a state as the mean over this many rollouts, the state and copies nudged by --noise-floor "
                 "(where the noise floor is as wide as the candidates' spread)")
      ->capture_default_str();
  app.add_option("--seed", config.seed, "seed of the bootstrap and the noise floor")->capture_default_str();
  app.add_flag("--json", json, "print the report as one JSON object, the only thing on stdout");
  CLI11_PARSE(app, argc, argv);
  mju_user_warning = [](const char* message) { std::cerr << "hipode-value-check: MuJoCo: " << message << std::endl; };

  try {
    const fs::path config_path = fs::path(run_dir) / "config.json", ckpt = fs::path(run_dir) / "augmenter.ckpt";
    std::ifstream in(config_path);
    if (!in) throw std::runtime_error(config_path.string() + ": cannot read it (is --run a hipode-augment run folder?)");
    const nlohmann::json run = nlohmann::json::parse(in, nullptr, false);
    if (run.is_discarded() || !run.is_object() || !run.contains("config"))
      throw std::runtime_error(config_path.string() + ": not a hipode-augment config.json (no \"config\" object)");
    augment::HipodeConfig hipode;
    try {
      hipode = augment::config_from_json(run["config"]);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(config_path.string() + ": " + e.what() + " (only method hipode has a value to check)");
    }
    if (hipode.method != augment::Method::kHipode)
      throw std::runtime_error(config_path.string() + ": method " + augment::to_string(hipode.method) +
                               "; only method hipode proposes candidates");
    if (!fs::exists(ckpt)) throw std::runtime_error(ckpt.string() + ": missing (has the run finished training?)");
    if (data_file.empty()) data_file = run.value("input", std::string());
    if (data_file.empty()) throw std::runtime_error(config_path.string() + ": no \"input\"; give --data");
    const auto shard = run.value("shard", 0u), shards = run.value("shards", 1u);

    const data::Dataset file = data::read_d4rl(data_file);
    std::string task_name = run.value("task", std::string());
    if (task_name.empty()) task_name = streaming::task_from_metadata(file);
    const auto task = tasks::Task::make(task_name);
    nn::TransitionDataset shard_data;
    streaming::append_rows(file, streaming::plan_shard(file, shard, shards), shard_data);
    augment::TrueModel true_model = augment::task_true_model(*task);
    augment::Augmenter augmenter(hipode, std::move(shard_data), std::move(true_model));
    try {
      augmenter.load(ckpt.string());
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string(e.what()) + " (is --data the run's input, " +
                               run.value("input", std::string("?")) + "?)");
    }
    if (!augmenter.trained())
      throw std::runtime_error(fmt::format("{}: step {} of {}: the models are not trained yet", ckpt.string(),
                                           augmenter.step(), hipode.train_steps));
    config.candidates = candidates > 0 ? candidates : hipode.candidates;
    config.discount = discount > 0 ? discount : hipode.discount;
    const actors::Policy policy = actors::make_policy("actor:" + policy_file, *task, 0, actor_hidden, 1.0f);
    const fidelity::ValueCheckReport report = fidelity::check_values(augmenter, task, policy, config);
    if (json) {
      nlohmann::json j = report.to_json();
      j["command"] = std::vector<std::string>(argv, argv + argc);
      j["run"] = run_dir;
      j["policy"] = policy_file;
      j["task"] = task->name();
      std::cout << j.dump() << std::endl;
    } else {
      print_table(run_dir, policy_file, report);
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "hipode-value-check: " << e.what() << std::endl;
    return 2;
  }
}
