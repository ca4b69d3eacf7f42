// hipode-produce: publishes a D4RL-format HDF5 file (ours or a real D4RL file) on the bus
// as an accounted stream, sharded by episode. The whole file is read and validated before
// anything is published, so a bad file never starts a stream; a stream stopped by a signal
// or a bus error ends with an EndOfStream saying it was aborted and why.
// Exit code: 0 published (and, with --expect-readers, every reader has it), 1 bad input,
// 2 other error, 3 readers did not report the whole stream, 4 interrupted.
#include <spdlog/spdlog.h>

#include <csignal>
#include <filesystem>
#include <iostream>

#include <nlohmann/json.hpp>

#include "bus/cli.hpp"
#include "bus/status.hpp"
#include "data/d4rl_hdf5.hpp"
#include "runtime/announce.hpp"
#include "runtime/process_setup.hpp"
#include "streaming/dataset_stream.hpp"

using namespace hipode;

namespace {

const std::atomic<bool>& g_stop = runtime::stop_requested();

}  // namespace

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{
      "Publish a D4RL-format HDF5 file on the bus as an accounted transition stream, sharded by episode.\n"
      "Shard k of N publishes the episodes whose index % N == k; run N of them (any mix of DDS vendors)."};
  bus::BusOptions bus_options;
  bus_options.add_to(app);
  std::string file, stream = "real", task, dataset_name, name, origin = "real", generator_id;
  uint32_t shard = 0, shards = 1, batch = 256, wait_readers = 0, expect_readers = 0;
  double rate = 0, linger_s = 30, wait_readers_s = 30;
  size_t replay_capacity = streaming::PublishOptions{}.replay_capacity;
  bool json = false;
  app.add_option("file", file, "D4RL-format HDF5 file (observations, actions, rewards, terminals, timeouts, "
                               "next_observations; infos/* and metadata/* optional)")
      ->required();
  app.add_option("--stream", stream, "stream name")->capture_default_str();
  app.add_option("--shard", shard, "this process's shard index k (0-based)")->capture_default_str();
  app.add_option("--shards", shards, "number of shards N (processes publishing this file)")
      ->check(CLI::Range(1u, 1024u))
      ->capture_default_str();
  app.add_option("--batch", batch, "transitions per batch (batches may span episodes)")
      ->check(CLI::Range(1u, 1u << 20))
      ->capture_default_str();
  app.add_option("--task", task, "task name for the description (default: the file's metadata task/env_name)");
  app.add_option("--dataset-name", dataset_name, "dataset name for the description (default: the file's stem)");
  app.add_option("--name", name, "this writer's name in reports (default: produce/shard<k>)");
  app.add_option("--origin", origin, "what the rows are: real, or synthetic (e.g. a recorded augmenter stream)")
      ->check(CLI::IsMember({"real", "synthetic"}))
      ->capture_default_str();
  app.add_option("--generator-id", generator_id, "for synthetic rows: who made them (carried in every batch)");
  bus::add_wait_for_readers_options(app, wait_readers, wait_readers_s);
  bus::add_expect_readers_options(app, expect_readers, linger_s);
  bus::add_rate_option(app, rate);
  bus::add_replay_capacity_option(app, replay_capacity);
  app.add_flag("--json", json, "print a JSON summary on stdout");
  CLI11_PARSE(app, argc, argv);
  bus_options.apply_logging();
  if (shard >= shards) {
    spdlog::error("--shard {} is not below --shards {}: shards are numbered 0..{}", shard, shards, shards - 1);
    return 1;
  }
  if (name.empty()) name = "produce/shard" + std::to_string(shard);

  data::Dataset dataset;
  const auto read_start = std::chrono::steady_clock::now();
  try {
    // Every row checked (shapes, lengths, bools, NaN/Inf) before the stream starts.
    dataset = data::read_d4rl(file);
  } catch (const data::DatasetError& e) {
    spdlog::error("{}", e.what());
    spdlog::error("not publishing: fix or re-create the file (hipode-collect writes valid ones); "
                  "nothing was put on stream '{}'", stream);
    return 1;
  } catch (const std::exception& e) {
    spdlog::error("{}: {}", file, e.what());
    return 1;
  }
  const double read_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - read_start).count();
  if (dataset.size() == 0) {
    spdlog::error("{}: the file holds no transitions; not publishing: nothing was put on stream '{}'", file, stream);
    return 1;
  }

  try {
    const streaming::ShardPlan plan = streaming::plan_shard(dataset, shard, shards);
    msg::DatasetDescription description = streaming::describe_dataset(dataset, stream, shards);
    description.task = task.empty() ? streaming::task_from_metadata(dataset) : task;
    if (description.task.empty()) {
      description.task = "unknown";
      spdlog::warn("{}: no task in the metadata (task, env_name); pass --task to name it", file);
    }
    description.dataset = dataset_name.empty() ? std::filesystem::path(file).stem().string() : dataset_name;
    description.source = "hipode-produce " + std::filesystem::path(file).filename().string();
    spdlog::info("{}: {} transitions, {} episodes (obs {}, action {}) read in {:.2f} s; shard {} of {}: {} episodes, "
                 "{} transitions",
                 file, dataset.size(), description.episode_count, description.obs_dim, description.action_dim,
                 read_seconds, shard, shards, plan.episodes, plan.size());

    runtime::stop_on_signals();
    auto participant = bus::make_participant(bus_options.config(name));
    bus::StatusPublisher status(*participant, name, "producer");
    status.set_streams({}, {stream});
    streaming::PublishOptions options;
    options.stream = stream;
    options.writer_name = name;
    options.origin = origin == "synthetic" ? msg::Origin::Synthetic : msg::Origin::Real;
    options.generator_id = generator_id;
    options.batch = batch;
    options.rate = rate;
    options.wait_readers = wait_readers;
    options.wait_readers_timeout = std::chrono::milliseconds(int64_t(wait_readers_s * 1000));
    options.expect_readers = expect_readers;
    options.linger = std::chrono::milliseconds(int64_t(linger_s * 1000));
    options.replay_capacity = replay_capacity;
    options.stop = &g_stop;
    options.on_start = [&](uint64_t transitions, uint64_t batches) {
      spdlog::info("publishing {} transitions in {} batches of {} on stream '{}' as '{}' ({})", transitions, batches,
                   batch, stream, name, participant->config().describe());
      runtime::announce(json, "publishing", transitions);
      status.set_metric("transitions", double(transitions));
      status.running(fmt::format("publishing '{}': 0/{}", stream, transitions), 0, 0);
    };
    options.on_progress = [&](uint64_t done) {
      status.running(fmt::format("publishing '{}': {}/{}", stream, done, plan.size()), 0, done);
    };
    options.on_finished = [&](const streaming::PublishSummary& s) {
      if (s.aborted) {
        spdlog::error("stream '{}' ended as aborted: {}", stream, s.abort_reason);
        return;
      }
      spdlog::info("published {} transitions in {} batches in {:.2f} s ({:.0f} transitions/s)", s.transitions,
                   s.batches, s.seconds, s.transitions / std::max(s.seconds, 1e-9));
      if (expect_readers)
        status.running(fmt::format("published {}; waiting for {} reader(s)", s.transitions, expect_readers), 0,
                       s.transitions);
      runtime::announce(json, "published", s.batches);
    };
    const streaming::PublishSummary summary = streaming::publish_dataset(*participant, dataset, plan, description, options);
    if (summary.replay_requests)
      spdlog::info("answered {} replay requests, {} batches resent", summary.replay_requests, summary.batches_resent);
    const bool readers_ok = summary.complete_readers >= expect_readers;
    if (expect_readers && !readers_ok && !summary.aborted)
      spdlog::error("only {} of {} readers reported the whole stream within {} s (--linger); {}", summary.complete_readers,
                    expect_readers, linger_s, summary.readers);
    if (json) {
      nlohmann::json j{{"file", file},
                       {"stream", stream},
                       {"writer", name},
                       {"vendor", bus_options.vendor},
                       {"shard", shard},
                       {"shards", shards},
                       {"file_transitions", dataset.size()},
                       {"file_episodes", description.episode_count},
                       {"shard_episodes", plan.episodes},
                       {"batches", summary.batches},
                       {"transitions", summary.transitions},
                       {"read_seconds", read_seconds},
                       {"seconds", summary.seconds},
                       {"transitions_per_s", summary.transitions / std::max(summary.seconds, 1e-9)},
                       {"replay_requests", summary.replay_requests},
                       {"batches_resent", summary.batches_resent},
                       {"complete_readers", summary.complete_readers},
                       {"aborted", summary.aborted},
                       {"abort_reason", summary.abort_reason}};
      std::cout << j.dump() << std::endl;
    }
    status.set_metric("complete_readers", double(summary.complete_readers));
    if (summary.aborted)
      status.failed("aborted: " + summary.abort_reason);
    else if (!readers_ok)
      status.failed(fmt::format("published {}; {} of {} readers complete", summary.transitions, summary.complete_readers,
                                expect_readers));
    else
      status.done(fmt::format("published {} to {} reader(s)", summary.transitions, summary.complete_readers), 0,
                  summary.transitions);
    if (summary.aborted) return 4;
    return readers_ok ? 0 : 3;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
}
