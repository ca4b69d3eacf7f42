// An experiment description (deploy/experiments/*.yaml, schema in experiments/README.md) and its
// plan: every job the experiment needs, with the command that does it, what it makes and what it
// waits for. Three kinds of job:
//   dataset   makes data/<dataset>.hdf5 from its recipe when missing (hipode-make-datasets), and
//             measures the real data's fidelity against the simulator (about 0: the yardstick);
//   augment   makes one condition's synthetic file of a dataset with one augmenter seed
//             (hipode-augment, then hipode-fidelity on the result);
//   learn     trains one learner with one seed on the real file plus the condition's synthetic
//             file (hipode-learn on files), and leaves a record.
// Records (small JSON, committed) go under results/<name>/; everything bulky (synthetic files,
// run folders, checkpoints, logs) under work/<name>/, ignored by git and remade on demand.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace hipode::experiment {

namespace fs = std::filesystem;

// A description that cannot be used: the message names the file and the key.
struct ExperimentError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Condition {
  std::string name;                       // e.g. real, hipode, nov
  bool augmented = false;                 // false: real data only
  std::vector<std::string> augment_args;  // hipode-augment options that make this condition's file
  // Learn from another condition's synthetic file instead of making one: a lever of the learner
  // alone (its share or amount) needs no file of its own.
  std::string synthetic_from;
  // This condition's own budget settings (none: the experiment's budget).
  std::optional<double> synthetic_share, synthetic_amount;
  std::optional<std::int64_t> augment_steps;

  bool makes_file() const { return augmented && synthetic_from.empty(); }
  const std::string& file_condition() const { return synthetic_from.empty() ? name : synthetic_from; }
};

struct LearnerSpec {
  std::string name;                       // e.g. td3bc
  std::string algo;                       // hipode-learn --algo
  std::vector<std::string> args;          // further hipode-learn options
  std::vector<std::string> datasets;      // empty: every dataset of the experiment
};

struct Budget {
  std::int64_t learn_steps = 200000;
  std::int64_t eval_every = 10000;
  int eval_episodes = 10;
  double synthetic_share = 0.1;
  double synthetic_amount = 0.5;          // synthetic transitions per real transition
  std::int64_t augment_steps = 20000;
};

// What the experiment set out to show, fixed before any result and checked by `report` for every
// learner: the treatment's paired gain over the control (same seed), pooled over the learner's
// datasets, at least `mean_gain`; its CI above 0 on at least the fraction `ci_above_zero` of them;
// no Holm-significant loss on any (if `no_significant_loss`); and a pooled paired gain above 0
// over each condition of `above`.
struct Goal {
  std::string treatment, control;
  double mean_gain = 0;
  double ci_above_zero = 0;
  bool no_significant_loss = true;
  std::vector<std::string> above;
};

// Seeds added to some (learner, dataset) cells after the answer of the experiment's own seeds,
// e.g. where its CI straddled 0 (docs/evidence.md, "Statistics"): their jobs run after every other,
// and the report gives them apart, as a second look beside the answer, never in place of it.
struct MoreSeeds {
  std::vector<std::uint64_t> seeds;                         // none of the experiment's own seeds
  std::vector<std::pair<std::string, std::string>> cells;  // (learner, dataset)
  // The conditions they run, in the description's order (every condition unless listed): a
  // baseline added to the grid later need not run at every more seed.
  std::vector<std::string> conditions;
  // The augmenter seeds of their synthetic files, the k-th more seed taking augment_seeds[k % count]
  // (files of seeds not among the experiment's own are made for them); none: the experiment's rule.
  // Fresh files make the second look test the method, not one file per condition.
  std::vector<std::uint64_t> augment_seeds;

  bool runs(const std::string& condition) const;
};

struct Experiment {
  std::string name;
  fs::path description;                   // the YAML file
  std::vector<std::string> datasets;      // "<task>-<kind>", in run order
  std::vector<Condition> conditions;
  std::vector<LearnerSpec> learners;
  std::vector<std::uint64_t> seeds;
  std::vector<std::uint64_t> augment_seeds;
  Budget budget;
  std::optional<Goal> goal;               // none: the report checks no goal
  std::optional<MoreSeeds> more_seeds;    // none: every cell has `seeds` alone
  // Holm's family in the report: each learner and contrast over its datasets (false, the default:
  // a method against its controls on many datasets), or each learner over all its contrasts and
  // datasets (true: many levers on one dataset, each corrected for the others).
  bool holm_over_contrasts = false;
  // The order of a dataset's learner runs: seed by seed (false, the default: a finished seed pairs
  // every condition), or condition by condition (true: all seeds of one condition, its files made
  // just before; for many conditions on one dataset, where each finished condition is a whole
  // contrast and a new machine remakes only the files its runs reach). No record depends on it.
  bool condition_major = false;
  double dataset_scale = 1;               // hipode-make-datasets --scale (1: D4RL sizes; tests use less)
  // Where things go; relative to the working directory (the repository root).
  fs::path data_dir = "data";
  fs::path work_dir;                      // work/<name>
  fs::path results_dir;                   // results/<name>

  fs::path dataset_file(const std::string& dataset) const;  // as hipode-make-datasets names it
  bool is_more_seed(std::uint64_t seed) const;              // a seed of `more_seeds`, not of `seeds`

  const Condition& condition(const std::string& name) const;
  const LearnerSpec& learner(const std::string& name) const;
  bool learner_runs_on(const LearnerSpec& learner, const std::string& dataset) const;
  // A condition's budget: its own setting, else the experiment's.
  double synthetic_share_of(const Condition& c) const { return c.synthetic_share.value_or(budget.synthetic_share); }
  double synthetic_amount_of(const Condition& c) const { return c.synthetic_amount.value_or(budget.synthetic_amount); }
  std::int64_t augment_steps_of(const Condition& c) const { return c.augment_steps.value_or(budget.augment_steps); }
  // The most synthetic transitions per real one that any condition learning from `file_condition`'s
  // file takes (what its file must hold).
  double synthetic_amount_taken_from(const std::string& file_condition) const;
  std::uint64_t augment_seed_for(std::uint64_t learner_seed, std::size_t seed_index) const;
};

// Reads and checks a description; `overrides` are "key=value" on budget keys and name
// (e.g. budget.learn_steps=2000, name=smoke) for quick tries.
Experiment load_experiment(const fs::path& path, const std::vector<std::string>& overrides = {});

enum class JobKind { kDataset, kAugment, kLearn };
const char* to_string(JobKind kind);

struct Command {
  std::vector<std::string> argv;  // program path first
  fs::path stdout_path, stderr_path;
};

struct Job {
  JobKind kind = JobKind::kDataset;
  std::string id;                 // "dataset/hopper-random", "augment/hopper-random/hipode/a0",
                                  // "learn/hopper-random/td3bc/hipode/s0"
  std::string dataset, condition, learner, algo;
  std::uint64_t seed = 0;         // learner seed (learn) or augmenter seed (augment)
  std::uint64_t augment_seed = 0; // learn: the augmenter seed of its synthetic file
  std::vector<Command> commands;  // run in order; the job fails at the first that fails
  fs::path record;                // results/...json: the job is done once it exists
  fs::path run_dir;               // work/... folder of its outputs and logs
  fs::path data_file;             // dataset: the real file; augment: the synthetic file
  std::vector<std::string> needs; // ids of jobs that must be done first
  bool more_seed = false;         // learn: a seed of `more_seeds` (a second look); augment: a file only they use
};

// Every job, in run order (dataset by dataset; within one: the data, its synthetic files, then
// learner runs seed-major so that every finished block of seeds compares all conditions), then the
// learner runs of `more_seeds`, cell by cell, seed-major.
std::vector<Job> plan(const Experiment& experiment, const fs::path& bin_dir);

}  // namespace hipode::experiment
