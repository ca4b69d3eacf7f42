// Dataset recipes (deploy/datasets/<task>.yaml, schema in deploy/README.md): the kinds of D4RL-style
// dataset of one task and the hipode-collect segments that make each. Read by hipode-make-datasets.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace hipode::launch {

struct SegmentRecipe {
  std::string name, policy;  // policy: random | actor:<checkpoint>
  uint64_t steps = 0;
  double noise = 0;
  bool sample = false;
};

struct Kind {
  std::string name, description;
  std::vector<SegmentRecipe> segments;
};

struct Recipe {
  std::string task;
  uint64_t seed = 0;
  std::vector<int> actor_hidden{256, 256};
  std::vector<Kind> kinds;
  std::string default_kind;  // "" if none; else one of kinds
  double default_scale = 1;

  const Kind* find(const std::string& kind) const;
};

// A recipe that cannot be used: the message names the file, the kind and the key.
struct RecipeError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

Recipe read_recipe(const std::string& path);

}  // namespace hipode::launch
