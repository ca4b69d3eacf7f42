// Behaviour policies from their command-line spelling (see policies.hpp). The seeds' xor
// constants are part of every dataset recipe's reproducibility: do not change them.
#include "actors/policies.hpp"

#include <algorithm>
#include <memory>

#include "nn/checkpoint.hpp"
#include "nn/learners/replay.hpp"
#include "nn/learners/sac.hpp"
#include "nn/models.hpp"

namespace hipode::actors {
namespace {

// The actor of a TD3+BC checkpoint acting on raw observations (normalized as in training).
Policy load_actor_policy(const std::string& path, const tasks::Task& task, const std::vector<int>& hidden,
                         float max_action) {
  struct Actor {
    nn::ParamLayout layout;
    nn::DeterministicActor actor;
    nn::Parameters params;
    nn::StateNormalizer normalizer;
    nn::ActorWorkspace workspace;
    nn::Matrix obs;
  };
  auto a = std::make_shared<Actor>();
  a->actor = nn::DeterministicActor(task.observation_dim(), task.action_dim(), hidden, max_action, a->layout);
  a->params = nn::Parameters(a->layout, false);
  a->normalizer = nn::StateNormalizer::identity(task.observation_dim());
  try {
    nn::CheckpointReader reader(path);
    reader.read_parameters("actor", a->params);
    a->normalizer.load(reader, "normalizer");
  } catch (const nn::CheckpointError& e) {
    throw PolicyError(std::string(e.what()) + " (is it a TD3+BC checkpoint of task '" + task.name() +
                      "'? --actor-hidden must list its hidden layer sizes)");
  }
  a->obs.resize(task.observation_dim(), 1);
  return [a](std::span<const double> observation, std::span<double> action) {
    for (size_t i = 0; i < observation.size(); ++i) a->obs(static_cast<Eigen::Index>(i), 0) = float(observation[i]);
    a->normalizer.apply(a->obs);
    const nn::Matrix& out = a->actor.forward(a->params, a->workspace, a->obs);
    for (size_t i = 0; i < action.size(); ++i) action[i] = out(static_cast<Eigen::Index>(i), 0);
  };
}

// The tanh-Gaussian policy of a hipode-train-behaviour actor file, sampled (a ~ pi(.|s), as
// SAC acted while it trained) with standard-normal noise from a generator seeded by `seed`.
Policy load_sampled_policy(const std::string& path, const tasks::Task& task, const std::vector<int>& hidden,
                           float max_action, std::uint64_t seed) {
  struct Sampled {
    nn::LoadedPolicy loaded;
    nn::StateNormalizer normalizer;
    nn::TanhGaussianWorkspace workspace;
    nn::Matrix obs, noise;
    tasks::Rng rng{0};
  };
  auto s = std::make_shared<Sampled>();
  try {
    s->loaded = nn::load_policy_file(path, task.observation_dim(), task.action_dim(), hidden, max_action);
    s->normalizer = nn::StateNormalizer::identity(task.observation_dim());
    s->normalizer.load(nn::CheckpointReader(path), "normalizer");
  } catch (const nn::CheckpointError& e) {
    throw PolicyError(std::string(e.what()) + " (sample=1 needs an actor file of hipode-train-behaviour for task '" +
                      task.name() + "'; --actor-hidden must list its hidden layer sizes)");
  }
  s->rng.reseed(seed);
  s->obs.resize(task.observation_dim(), 1);
  s->noise.resize(task.action_dim(), 1);
  return [s](std::span<const double> observation, std::span<double> action) {
    for (size_t i = 0; i < observation.size(); ++i) s->obs(static_cast<Eigen::Index>(i), 0) = float(observation[i]);
    s->normalizer.apply(s->obs);
    for (Eigen::Index i = 0; i < s->noise.rows(); ++i) s->noise(i, 0) = float(s->rng.normal());
    s->loaded.policy.sample(s->loaded.policy_params, s->workspace, s->obs, s->noise);
    for (size_t i = 0; i < action.size(); ++i) action[i] = s->workspace.action(static_cast<Eigen::Index>(i), 0);
  };
}

}  // namespace

Policy make_policy(const std::string& spec, const tasks::Task& task, std::uint64_t seed,
                   const std::vector<int>& actor_hidden, float max_action, bool sample) {
  if (spec == "random") return uniform_random_policy(task, seed ^ 0x5DEECE66DULL);
  if (spec.rfind("actor:", 0) == 0 && spec.size() > 6) {
    if (sample) return load_sampled_policy(spec.substr(6), task, actor_hidden, max_action, seed ^ 0x2545F4914F6CDD1DULL);
    return load_actor_policy(spec.substr(6), task, actor_hidden, max_action);
  }
  throw PolicyError("unknown --policy '" + spec + "': use 'random' or 'actor:<TD3+BC checkpoint file>'");
}

// `policy` with N(0, noise^2) added to every action component, clipped to the control range.
Policy with_noise(Policy policy, const tasks::Task& task, double noise, std::uint64_t seed) {
  std::vector<std::pair<double, double>> ranges;
  for (int i = 0; i < task.action_dim(); ++i) ranges.emplace_back(task.ctrl_low(i), task.ctrl_high(i));
  if (noise <= 0) return policy;
  auto rng = std::make_shared<tasks::Rng>(seed);
  return [policy = std::move(policy), rng, ranges, noise](std::span<const double> observation, std::span<double> action) {
    policy(observation, action);
    for (size_t i = 0; i < action.size(); ++i)
      action[i] = std::clamp(action[i] + noise * rng->normal(), ranges[i].first, ranges[i].second);
  };
}

}  // namespace hipode::actors
