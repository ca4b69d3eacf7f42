// Which offline learner hipode-learn trains and with what configuration: CORL's defaults (the
// config structs of common/nn/learners), the main hyperparameters overridable, all of it written
// to the run's config.json.
#pragma once

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "nn/learners/cql.hpp"
#include "nn/learners/iql.hpp"
#include "nn/learners/td3_bc.hpp"

namespace hipode::learn {

enum class Algorithm { Td3Bc, Iql, Cql };
Algorithm parse_algorithm(const std::string& name);  // "td3bc", "iql", "cql"; std::invalid_argument otherwise
const char* to_string(Algorithm algorithm);           // the spelling parse_algorithm takes

struct AlgorithmConfigs {
  nn::Td3BcConfig td3bc;
  nn::IqlConfig iql;
  nn::CqlConfig cql;
};

// The learner of `algorithm` built from its config; `seed` seeds init and noise, `steps` is the
// run length (IQL's actor learning-rate schedule spans it, as CORL's max_timesteps).
std::unique_ptr<nn::Learner> make_learner(Algorithm algorithm, AlgorithmConfigs configs, std::uint64_t seed,
                                          std::int64_t steps, int obs_dim, int act_dim, nn::StateNormalizer normalizer);

// Every field of the algorithm's config, by its CORL name where there is one.
nlohmann::json config_json(Algorithm algorithm, const AlgorithmConfigs& configs);

}  // namespace hipode::learn
