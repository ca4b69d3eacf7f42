#include "learn/file_input.hpp"

#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "data/d4rl_hdf5.hpp"
#include "streaming/dataset_stream.hpp"

namespace hipode::learn {

namespace {

void add_file(MixedReplay& replay, const data::Dataset& dataset, DataSide side) {
  const streaming::ShardPlan plan = streaming::plan_shard(dataset, 0, 1);
  constexpr uint32_t kChunk = 4096;
  msg::TransitionBatch batch;
  for (uint64_t first = 0; first < plan.size(); first += kChunk) {
    streaming::fill_batch(dataset, plan, first, uint32_t(std::min<uint64_t>(kChunk, plan.size() - first)), batch);
    replay.add(batch, side);
  }
}

}  // namespace

FileReplay load_replay_files(const std::string& real_file, const std::vector<std::string>& synthetic_files,
                             double synthetic_share, const std::string& real_stream) {
  const data::Dataset real = data::read_d4rl(real_file);
  if (real.size() == 0) throw std::runtime_error(real_file + ": no transitions");
  const int obs_dim = int(real.shape.observation_dim), act_dim = int(real.shape.action_dim);
  FileReplay out{MixedReplay(obs_dim, act_dim, synthetic_files.empty() ? 0.0 : synthetic_share),
                 streaming::describe_dataset(real, real_stream, 1)};
  out.description.task = streaming::task_from_metadata(real);
  out.description.dataset = std::filesystem::path(real_file).stem().string();
  out.description.source = real_file;
  out.replay.reserve(real.size(), 0);
  add_file(out.replay, real, DataSide::Real);
  for (const auto& file : synthetic_files) {
    data::ReadOptions options;
    options.expected_observation_dim = real.shape.observation_dim;
    options.expected_action_dim = real.shape.action_dim;
    add_file(out.replay, data::read_d4rl(file, options), DataSide::Synthetic);
  }
  out.replay.canonicalize();
  return out;
}

std::size_t synthetic_limit(double amount, std::size_t real_transitions) {
  return std::size_t(std::llround(amount * double(real_transitions)));
}

}  // namespace hipode::learn
