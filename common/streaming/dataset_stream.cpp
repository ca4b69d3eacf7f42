#include "streaming/dataset_stream.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "bus/stream.hpp"
#include "data/d4rl_hdf5.hpp"

namespace hipode::streaming {

ShardPlan plan_shard(const data::Dataset& dataset, uint32_t shard, uint32_t shards) {
  if (shards == 0 || shard >= shards)
    throw std::invalid_argument("shard " + std::to_string(shard) + " of " + std::to_string(shards) +
                                ": the shard index must be below the shard count");
  ShardPlan plan;
  plan.shard = shard;
  plan.shards = shards;
  const auto episodes = data::segment_episodes(dataset);
  for (size_t e = shard; e < episodes.size(); e += shards) {
    ++plan.episodes;
    for (size_t row = episodes[e].begin; row < episodes[e].end; ++row) {
      plan.rows.push_back(row);
      plan.episode_ids.push_back(static_cast<int64_t>(e));
      plan.step_ids.push_back(static_cast<int32_t>(row - episodes[e].begin));
    }
  }
  return plan;
}

msg::DatasetDescription describe_dataset(const data::Dataset& dataset, const std::string& stream,
                                         uint32_t writer_count) {
  msg::DatasetDescription d;
  d.stream = stream;
  d.obs_dim = static_cast<uint32_t>(dataset.shape.observation_dim);
  d.action_dim = static_cast<uint32_t>(dataset.shape.action_dim);
  d.transition_count = dataset.size();
  d.episode_count = data::segment_episodes(dataset).size();
  d.writer_count = writer_count;
  const size_t n = dataset.size(), obs = d.obs_dim;
  // Two passes in double: the mean first, then squared deviations (no cancellation).
  std::vector<double> mean(obs, 0.0), var(obs, 0.0);
  double reward_mean = 0, reward_var = 0;
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < obs; ++j) mean[j] += dataset.observations[i * obs + j];
    reward_mean += dataset.rewards[i];
  }
  if (n) {
    for (auto& m : mean) m /= double(n);
    reward_mean /= double(n);
  }
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < obs; ++j) {
      const double x = dataset.observations[i * obs + j] - mean[j];
      var[j] += x * x;
    }
    const double r = dataset.rewards[i] - reward_mean;
    reward_var += r * r;
  }
  d.obs_mean.resize(obs);
  d.obs_std.resize(obs);
  for (size_t j = 0; j < obs; ++j) {
    d.obs_mean[j] = static_cast<float>(mean[j]);
    d.obs_std[j] = static_cast<float>(n ? std::sqrt(var[j] / double(n)) : 0.0);
  }
  d.reward_mean = static_cast<float>(reward_mean);
  d.reward_std = static_cast<float>(n ? std::sqrt(reward_var / double(n)) : 0.0);
  return d;
}

std::string task_from_metadata(const data::Dataset& dataset) {
  for (const char* key : {"task", "env_name", "env", "environment"}) {
    const auto it = dataset.metadata.find(key);
    if (it == dataset.metadata.end()) continue;
    const auto* value = std::get_if<std::string>(&it->second);
    if (!value || value->empty()) continue;
    // "hopper-medium-v2", "Hopper-v4", "half_cheetah" -> the task's own name.
    std::string name;
    for (char c : value->substr(0, value->find('-')))
      if (c != '_') name += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    for (const char* task : {"hopper", "halfcheetah", "walker2d"})
      if (name == task) return name;
    if (name == "walker") return "walker2d";
    return *value;
  }
  return "";
}

// ---------------------------------------------------------------------------------------------
// Publishing

bus::StreamWriterOptions shard_writer_options(const PublishOptions& options, uint32_t obs_dim, uint32_t action_dim) {
  if (options.batch == 0) throw std::invalid_argument("publish: batch size 0");
  bus::StreamWriterOptions writer_options;
  writer_options.stream = options.stream;
  writer_options.writer_name = options.writer_name;
  writer_options.origin = options.origin;
  writer_options.generator_id = options.generator_id;
  writer_options.obs_dim = obs_dim;
  writer_options.action_dim = action_dim;
  writer_options.replay_capacity = options.replay_capacity;
  return writer_options;
}

PublishSummary publish_dataset(bus::Participant& participant, const data::Dataset& dataset, const ShardPlan& plan,
                               const msg::DatasetDescription& description, const PublishOptions& options) {
  bus::StreamWriterOptions writer_options =
      shard_writer_options(options, static_cast<uint32_t>(dataset.shape.observation_dim),
                           static_cast<uint32_t>(dataset.shape.action_dim));
  // The dataset stays in memory, so every batch can be made again bit-exact.
  writer_options.regenerate = [&dataset, &plan](uint64_t first, uint32_t count, msg::TransitionBatch& batch) {
    if (first + count > plan.size()) return false;
    fill_batch(dataset, plan, first, count, batch);
    return true;
  };
  bus::StreamWriter writer(participant, writer_options);
  writer.describe(description);
  if (options.wait_readers && !writer.wait_for_matched_readers(options.wait_readers, options.wait_readers_timeout))
    spdlog::warn("fewer than {} readers matched after {} ms; publishing anyway", options.wait_readers,
                 options.wait_readers_timeout.count());
  return publish_rows(writer, dataset, plan, options);
}

PublishSummary publish_rows(bus::StreamWriter& writer, const data::Dataset& dataset, const ShardPlan& plan,
                            const PublishOptions& options) {
  using namespace std::chrono_literals;
  if (options.batch == 0) throw std::invalid_argument("publish_rows: batch size 0");
  PublishSummary summary;
  // (StreamWriter repeats the description and the end record itself: from Fast DDS to Cyclone
  // DDS a description written once was, in about one run of three, never delivered.)
  const uint64_t total = plan.size();
  const uint64_t batches = (total + options.batch - 1) / options.batch;
  if (options.on_start) options.on_start(total, batches);
  const auto start = std::chrono::steady_clock::now();
  auto next_report = start + 2s;
  try {
    for (uint64_t b = 0; b < batches; ++b) {
      if (options.stop && options.stop->load()) {
        summary.aborted = true;
        summary.abort_reason = "interrupted after " + std::to_string(b) + " of " + std::to_string(batches) + " batches";
        break;
      }
      const uint64_t first = b * options.batch;
      const uint32_t count = static_cast<uint32_t>(std::min<uint64_t>(options.batch, total - first));
      msg::TransitionBatch batch = writer.recycled_batch();
      fill_batch(dataset, plan, first, count, batch);
      writer.publish(std::move(batch));
      if (options.on_progress) options.on_progress(first + count);
      if (options.rate > 0)
        std::this_thread::sleep_until(start + std::chrono::microseconds(int64_t((b + 1) * 1e6 / options.rate)));
      if (std::chrono::steady_clock::now() > next_report) {
        spdlog::info("stream '{}' {}: published {} of {} batches", options.stream, options.writer_name, b + 1, batches);
        next_report += 2s;
      }
    }
  } catch (const std::exception& e) {
    // A stream cut off by an error says so in its end record.
    writer.finish(msg::StreamStatus::Aborted, std::string("publishing failed: ") + e.what());
    throw;
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (summary.aborted) writer.finish(msg::StreamStatus::Aborted, summary.abort_reason);
  else writer.finish();
  summary.batches = writer.batches_published();
  summary.transitions = writer.transitions_published();
  if (options.on_finished) options.on_finished(summary);
  if (options.expect_readers && !summary.aborted) {
    // Keep answering replay requests until the readers have everything (or a stop signal).
    const auto deadline = std::chrono::steady_clock::now() + options.linger;
    while (std::chrono::steady_clock::now() < deadline) {
      summary.complete_readers = writer.wait_for_complete_readers(options.expect_readers, 500ms);
      if (summary.complete_readers >= options.expect_readers) break;
      if (options.stop && options.stop->load()) break;
    }
  }
  summary.replay_requests = writer.replay_requests();
  summary.batches_resent = writer.batches_resent();
  summary.readers = writer.readers_text();
  return summary;
}

}  // namespace hipode::streaming
