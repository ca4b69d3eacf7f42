#include "recipe.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <set>

namespace hipode::launch {

const Kind* Recipe::find(const std::string& kind) const {
  const auto it = std::find_if(kinds.begin(), kinds.end(), [&](const Kind& k) { return k.name == kind; });
  return it == kinds.end() ? nullptr : &*it;
}

Recipe read_recipe(const std::string& path) {
  Recipe r;
  try {
    const YAML::Node root = YAML::LoadFile(path);
    if (!root.IsMap()) throw RecipeError(path + ": not a YAML map");
    static const std::set<std::string> keys{"task", "seed", "actor_hidden", "kinds", "default"};
    for (const auto& kv : root)
      if (!keys.count(kv.first.as<std::string>()))
        throw RecipeError(path + ": unknown key '" + kv.first.as<std::string>() + "' (task, seed, actor_hidden, kinds, default)");
    if (!root["task"] || !root["task"].IsScalar()) throw RecipeError(path + ": 'task' must name a task");
    r.task = root["task"].as<std::string>();
    if (root["seed"]) r.seed = root["seed"].as<uint64_t>();
    if (root["actor_hidden"]) r.actor_hidden = root["actor_hidden"].as<std::vector<int>>();
    for (int width : r.actor_hidden)
      if (width < 1 || width > 65536) throw RecipeError(path + ": 'actor_hidden' widths must lie in 1..65536");
    if (!root["kinds"] || !root["kinds"].IsMap()) throw RecipeError(path + ": 'kinds' must be a map");
    for (const auto& kv : root["kinds"]) {
      Kind k;
      k.name = kv.first.as<std::string>();
      const std::string at = path + ": kind '" + k.name + "'";
      if (!kv.second.IsMap()) throw RecipeError(at + " must be a map with 'segments'");
      if (r.find(k.name)) throw RecipeError(at + " is there twice");
      if (kv.second["description"]) k.description = kv.second["description"].as<std::string>();
      const YAML::Node segs = kv.second["segments"];
      if (!segs || !segs.IsSequence() || segs.size() == 0) throw RecipeError(at + " needs a non-empty list 'segments'");
      for (const auto& s : segs) {
        if (!s.IsMap()) throw RecipeError(at + ": every segment must be a map {name, policy, steps, ...}");
        SegmentRecipe seg;
        for (const auto& f : s) {
          const std::string key = f.first.as<std::string>();
          if (key == "name") seg.name = f.second.as<std::string>();
          else if (key == "policy") seg.policy = f.second.as<std::string>();
          else if (key == "steps") seg.steps = f.second.as<uint64_t>();
          else if (key == "noise") seg.noise = f.second.as<double>();
          else if (key == "sample") {
            const std::string v = f.second.as<std::string>();
            if (v != "0" && v != "1" && v != "true" && v != "false")
              throw RecipeError(at + ": a segment's sample must be 0, 1, true or false, not '" + v + "'");
            seg.sample = v == "1" || v == "true";
          }
          else throw RecipeError(at + ": unknown segment key '" + key + "' (name, policy, steps, noise, sample)");
        }
        if (seg.policy.empty() || seg.steps == 0) throw RecipeError(at + ": every segment needs policy and steps");
        if (seg.name.find_first_of(",=") != std::string::npos || seg.policy.find(',') != std::string::npos)
          throw RecipeError(at + ": names and policies cannot hold ',' or '='");
        if (!std::isfinite(seg.noise) || seg.noise < 0) throw RecipeError(at + ": a segment's noise must be >= 0");
        k.segments.push_back(seg);
      }
      r.kinds.push_back(k);
    }
    if (const YAML::Node d = root["default"]) {
      if (!d.IsMap() || !d["kind"]) throw RecipeError(path + ": 'default' must be {kind: K, scale: S}");
      r.default_kind = d["kind"].as<std::string>();
      if (d["scale"]) r.default_scale = d["scale"].as<double>();
      if (!r.find(r.default_kind)) {
        std::string kinds;
        for (const Kind& k : r.kinds) kinds += " " + k.name;
        throw RecipeError(path + ": default kind '" + r.default_kind + "' is not one of its kinds (kinds:" + kinds + ")");
      }
      if (!std::isfinite(r.default_scale) || r.default_scale <= 0)
        throw RecipeError(path + ": default scale must be a number > 0");
    }
  } catch (const YAML::Exception& e) {
    throw RecipeError(path + ": " + e.what());
  }
  return r;
}

}  // namespace hipode::launch
