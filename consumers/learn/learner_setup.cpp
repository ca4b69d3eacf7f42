#include "learn/learner_setup.hpp"

#include <stdexcept>

namespace hipode::learn {

Algorithm parse_algorithm(const std::string& name) {
  if (name == "td3bc" || name == "td3_bc") return Algorithm::Td3Bc;
  if (name == "iql") return Algorithm::Iql;
  if (name == "cql") return Algorithm::Cql;
  throw std::invalid_argument("unknown algorithm '" + name + "' (expected td3bc, iql or cql)");
}

const char* to_string(Algorithm algorithm) {
  switch (algorithm) {
    case Algorithm::Td3Bc: return "td3bc";
    case Algorithm::Iql: return "iql";
    case Algorithm::Cql: return "cql";
  }
  return "?";
}

std::unique_ptr<nn::Learner> make_learner(Algorithm algorithm, AlgorithmConfigs configs, std::uint64_t seed,
                                          std::int64_t steps, int obs_dim, int act_dim, nn::StateNormalizer normalizer) {
  switch (algorithm) {
    case Algorithm::Td3Bc:
      configs.td3bc.seed = seed;
      return std::make_unique<nn::Td3Bc>(configs.td3bc, obs_dim, act_dim, std::move(normalizer));
    case Algorithm::Iql:
      configs.iql.seed = seed;
      configs.iql.max_steps = steps;
      return std::make_unique<nn::Iql>(configs.iql, obs_dim, act_dim, std::move(normalizer));
    case Algorithm::Cql:
      configs.cql.seed = seed;
      return std::make_unique<nn::Cql>(configs.cql, obs_dim, act_dim, std::move(normalizer));
  }
  throw std::invalid_argument("make_learner: unknown algorithm");
}

nlohmann::json config_json(Algorithm algorithm, const AlgorithmConfigs& configs) {
  switch (algorithm) {
    case Algorithm::Td3Bc: {
      const auto& c = configs.td3bc;
      return {{"alpha", c.alpha},           {"discount", c.discount},       {"tau", c.tau},
              {"policy_noise", c.policy_noise}, {"noise_clip", c.noise_clip}, {"policy_freq", c.policy_freq},
              {"actor_lr", c.actor_lr},     {"critic_lr", c.critic_lr},     {"max_action", c.max_action},
              {"actor_hidden", c.actor_hidden}, {"critic_hidden", c.critic_hidden}};
    }
    case Algorithm::Iql: {
      const auto& c = configs.iql;
      return {{"discount", c.discount},   {"tau", c.tau},         {"iql_tau", c.expectile},
              {"beta", c.beta},           {"exp_adv_max", c.exp_adv_max}, {"actor_lr", c.actor_lr},
              {"qf_lr", c.qf_lr},         {"vf_lr", c.vf_lr},     {"max_action", c.max_action},
              {"hidden", c.hidden},       {"actor_lr_schedule", "cosine over the run's --steps"}};
    }
    case Algorithm::Cql: {
      const auto& c = configs.cql;
      return {{"discount", c.discount},
              {"soft_target_update_rate", c.tau},
              {"policy_lr", c.policy_lr},
              {"qf_lr", c.qf_lr},
              {"cql_alpha", c.cql_alpha},
              {"cql_n_actions", c.cql_n_actions},
              {"cql_temp", c.cql_temp},
              {"use_automatic_entropy_tuning", c.use_automatic_entropy_tuning},
              {"alpha_multiplier", c.alpha_multiplier},
              {"target_entropy", c.target_entropy == 0.0f ? "-act_dim" : std::to_string(c.target_entropy)},
              {"max_action", c.max_action},
              {"actor_hidden", c.actor_hidden},
              {"critic_hidden", c.critic_hidden}};
    }
  }
  return nlohmann::json::object();
}

}  // namespace hipode::learn
