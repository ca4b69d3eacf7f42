// Running an experiment's plan: jobs as child processes, a few at a time, niced, in plan order as
// their needs are met; a finished job leaves its record; a stopped runner leaves checkpoints the
// next `run` resumes from (hipode-learn and hipode-augment resume by themselves), and never redoes
// a job whose record exists. One runner per experiment (work/<name>/runner.lock); its state for
// `status`, `pause` and `resume` is work/<name>/runner.json.
#pragma once

#include <atomic>
#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "experiment.hpp"

namespace hipode::experiment {

struct RunOptions {
  int jobs = 1;                    // jobs at a time
  int nice = 19;                   // the runner's (and so its children's) niceness
  std::vector<std::string> only;   // job id prefixes to run (and what they need); empty: all
  bool skip_more_seeds = false;    // leave the jobs of `more_seeds` (the second look) for a later run
  const std::atomic<bool>* stop = nullptr;
  double progress_seconds = 60;    // a status line every N seconds
  // The folder of the hipode executables the jobs run. Once the runner holds its lock it copies
  // them to work/<name>/bin/ and runs the jobs from there, so that a build made meanwhile cannot
  // change (or, half written, break) a running experiment. Empty: the jobs' commands as planned.
  fs::path binaries_from;
};

// The ids of the jobs `run` does: the ones `options` selects (`only`, `skip_more_seeds`) that have
// no record, and whatever they need that is not at hand (a synthetic file of a finished augment
// job is remade if a learner still needs it).
std::set<std::string> jobs_to_do(const std::vector<Job>& jobs, const RunOptions& options);

// The commit each program of the jobs was built from, by its file name, as its --version says
// ("hipode-learn commit <sha>, ..."; runtime/build_stamp.hpp); "unknown" for a program that says
// nothing of the kind (built before it had --version). Records carry it as "built_from".
nlohmann::json programs_built_from(const std::vector<Job>& jobs);

// Runs what is left; returns the number of jobs that failed (their logs are named on stderr).
int run_plan(const Experiment& experiment, const std::vector<Job>& jobs, const RunOptions& options);

// What is done, running and left, with an ETA from the most recent rates: the runs this runner
// finished, else its learners running now, else the record of each kind that finished last
// (records of other machines and sessions are not this one's).
struct StatusLine {
  std::string id;
  std::string state;     // done | running | waiting | failed | left
  std::string detail;    // e.g. "step 120000/200000, 62.1"
};
// One dataset's block: its jobs (data, synthetic files, learner runs), which answer together; the
// runs of `more_seeds` form a last block of their own, "more-seeds".
struct BlockStatus {
  std::string name;  // the dataset, or more-seeds
  std::size_t done = 0, total = 0;  // done: its jobs with a record (a file made again for later runs counts)
  double eta_seconds = 0;  // until it is whole, the blocks before it done first (0 once whole)
};
struct Status {
  std::size_t done = 0, running = 0, left = 0, failed = 0;
  std::vector<BlockStatus> blocks;  // in run order
  double eta_seconds = 0;          // at eta_jobs jobs at a time
  int eta_jobs = 1;                // the runner's --jobs; 1 if no runner runs
  bool eta_guessed = false;        // some kinds of job have no finished run to measure yet
  int runner_pid = 0;              // 0: no runner running
  bool paused = false;
  std::vector<StatusLine> lines;
};
Status experiment_status(const Experiment& experiment, const std::vector<Job>& jobs);

// SIGSTOP / SIGCONT / SIGTERM to the running runner's process group (itself and its jobs).
// Throws ExperimentError if no runner is running.
void signal_runner(const Experiment& experiment, int signal);

// Helpers shared with the report and the tests.
// What makes a record, as records name it: the CPU, the build's instruction set and arithmetic,
// the compiler and the C library.
nlohmann::json machine_description();
nlohmann::json read_json(const fs::path& path);             // ExperimentError naming the file
void write_json_atomically(const fs::path& path, const nlohmann::json& j);
std::uint64_t file_digest(const fs::path& path);            // XXH3-64 of the whole file
// The evaluation summary of a run: last, mean of the last `k` evaluations, best (by score).
nlohmann::json summarize_evaluations(const nlohmann::json& evaluations, std::size_t k = 5);

}  // namespace hipode::experiment
