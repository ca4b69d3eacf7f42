// One run of hipode-train-behaviour as a class: a behaviour policy trained online with SAC
// (common/nn/learners/sac.hpp) in Hopper, HalfCheetah or Walker2d, as D4RL made its datasets'
// policies, in a run folder it resumes bit for bit.
//
// Run folder (BehaviourConfig::out):
//   run.json          task, seed and sizes of the run (a resume must match them)
//   checkpoint.ckpt   everything (networks, Adam, replay, RNGs, episode in progress), rewritten
//                     every checkpoint_every steps and when stopped
//   metrics.jsonl     one line per evaluation
//   returns.png       the evaluations so far beside D4RL's reference returns (after each, and on resume)
//   actors/actor-s<step>.ckpt + actors/index.csv
//                     the actor alone at each evaluation (hipode-collect --policy actor:<file>)
// Progress goes to stderr, a line per evaluation and checkpoint.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

#include "nn/learners/environment.hpp"
#include "nn/learners/sac.hpp"
#include "tasks/task.hpp"

namespace hipode::behaviour {

struct BehaviourConfig {
  std::string task = "hopper";           // hopper, halfcheetah or walker2d
  std::filesystem::path out;             // the run folder
  std::int64_t steps = 1'000'000;        // environment steps in total
  std::int64_t eval_every = 5000;        // evaluate and save the actor every N steps
  int eval_episodes = 10;                // deterministic episodes per evaluation
  std::int64_t checkpoint_every = 20000;
  std::uint64_t seed = 0;                // network init, exploration, batches, episode resets
  nn::SacOnlineConfig online;            // SAC and its replay; the critics take the actor's hidden
                                         // sizes, SAC this seed
};

// A run folder that cannot be used: it describes another run, or its checkpoint does not load.
struct BehaviourRunError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class BehaviourRun {
 public:
  // Opens the run folder: a new run, or the one its checkpoint holds. Throws BehaviourRunError
  // (another run's folder, a checkpoint that does not load) or std::runtime_error (a task whose
  // actuators are not [-1, 1], which the policy's max_action assumes).
  explicit BehaviourRun(BehaviourConfig config);
  BehaviourRun(const BehaviourRun&) = delete;
  BehaviourRun& operator=(const BehaviourRun&) = delete;

  // Trains until `steps` (true) or until `stop` is set (false), checkpointing either way.
  bool run(const std::atomic<bool>& stop);

  std::int64_t env_steps() const { return trainer_.env_steps(); }

 private:
  void evaluate(double steps_per_s);
  void save_checkpoint();

  BehaviourConfig config_;
  std::shared_ptr<const tasks::Task> task_;
  std::filesystem::path checkpoint_, metrics_, index_;
  // The trainer acts in train_env_ and is evaluated in eval_env_; both wrap an episode of
  // task_, so these members keep their addresses (the class does not move).
  tasks::Episode train_episode_, eval_episode_;
  nn::EpisodeEnv<tasks::Episode> train_env_, eval_env_;
  nn::SacOnlineTrainer trainer_;
};

}  // namespace hipode::behaviour
