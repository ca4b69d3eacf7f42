#pragma once
// Behaviour policies from their command-line spelling, for every program that rolls one
// (hipode-collect, hipode-render, hipode-bench-env). Target hipode::actors.
//   "random"        uniform actions in the control range
//   "actor:<file>"  the deterministic actor of a TD3+BC checkpoint or of a hipode-train-behaviour
//                   actor file (tanh(mean)), acting on raw observations normalized as in training
//   + sample        that actor file's tanh-Gaussian policy, sampled (as SAC acted while it trained)
//   + with_noise    N(0, noise^2) added to every action, clipped to the control range

#include "actors/rollout.hpp"

#include <stdexcept>
#include <string>
#include <vector>

namespace hipode::actors {

// A bad policy spelling or an unreadable/mismatched actor file; the message names the file and
// what to check.
struct PolicyError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// `seed` seeds the random policy or the sampling noise (a deterministic actor does not use it).
// actor_hidden: the actor's hidden layer sizes; max_action: its action bound.
Policy make_policy(const std::string& spec, const tasks::Task& task, std::uint64_t seed,
                   const std::vector<int>& actor_hidden, float max_action, bool sample = false);

// `policy` with N(0, noise^2) added to every action component (generator seeded by `seed`),
// clipped to the control range; noise <= 0 returns `policy` itself.
Policy with_noise(Policy policy, const tasks::Task& task, double noise, std::uint64_t seed);

}  // namespace hipode::actors
