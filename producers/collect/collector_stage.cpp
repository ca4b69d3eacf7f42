#include "collect/collector_stage.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <sstream>

#include "actors/policies.hpp"
#include "actors/rollout.hpp"
#include "data/d4rl_hdf5.hpp"
#include "runtime/build_info.hpp"
#include "streaming/dataset_stream.hpp"

namespace hipode::collect {

using actors::make_policy;
using actors::PolicyError;
using actors::with_noise;
using namespace std::chrono_literals;

std::string Segment::describe() const {
  std::ostringstream s;
  s << "policy=" << policy << ",steps=" << steps;
  if (noise > 0) s << ",noise=" << noise;
  if (sample) s << ",sample=1";
  if (!name.empty()) s << ",name=" << name;
  return s.str();
}

Segment parse_segment(const std::string& text) {
  Segment seg;
  bool has_steps = false;
  std::istringstream items(text);
  for (std::string item; std::getline(items, item, ',');) {
    const size_t eq = item.find('=');
    if (eq == std::string::npos) throw PolicyError("--segment '" + text + "': '" + item + "' is not key=value");
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    try {
      size_t used = 0;
      if (key == "policy") seg.policy = value;
      else if (key == "name") seg.name = value;
      else if (key == "steps") {
        const long long v = std::stoll(value, &used);
        if (used != value.size() || v < 1) throw std::invalid_argument(value);
        seg.steps = uint64_t(v);
        has_steps = true;
      } else if (key == "noise") {
        seg.noise = std::stod(value, &used);
        if (used != value.size() || !(seg.noise >= 0) || seg.noise > 100) throw std::invalid_argument(value);
      } else if (key == "sample") {
        if (value != "0" && value != "1" && value != "true" && value != "false") throw std::invalid_argument(value);
        seg.sample = value == "1" || value == "true";
      } else {
        throw PolicyError("--segment '" + text + "': unknown key '" + key + "' (policy, steps, noise, sample, name)");
      }
    } catch (const std::logic_error&) {
      throw PolicyError("--segment '" + text + "': bad value for '" + key + "': '" + value + "'");
    }
  }
  if (!has_steps) throw PolicyError("--segment '" + text + "': steps=N is required");
  return seg;
}

namespace {

// Seeds of segment k: segment 0 uses --seed as a single-policy run always did.
uint64_t segment_seed(uint64_t seed, size_t k) { return k == 0 ? seed : seed + 0x9E3779B97F4A7C15ULL * k; }

}  // namespace

std::string CollectorStageConfig::resolve() {
  if (out.empty() && publish.empty()) return "nothing to do: give --out file.hdf5 and/or --publish <stream>";
  if (name.empty()) name = "collect/" + task_name;
  if (segments.empty()) {
    Segment seg;
    seg.policy = policy;
    seg.steps = steps;
    seg.noise = noise;
    seg.sample = sample;
    segments.push_back(seg);
  }
  return "";
}

CollectorStage::CollectorStage(CollectorStageConfig config, bus::Participant* participant)
    : config_(std::move(config)), participant_(participant) {
  if (config_.needs_bus() && !participant_)
    throw std::invalid_argument("CollectorStage: publishing a stream needs a bus participant");
  if (config_.segments.empty())
    throw std::invalid_argument("CollectorStage: no segment to collect (CollectorStageConfig::resolve() makes one)");
}

CollectorStageResult CollectorStage::run(const std::atomic<bool>& stop,
                                         const std::function<void(std::uint64_t)>& on_publishing) {
  // The names of hipode-collect's options, so the steps below read as the options say.
  const std::string &task_name = config_.task_name, &out = config_.out, &publish = config_.publish,
                    &name = config_.name;
  const uint64_t seed = config_.seed;
  const std::vector<int>& actor_hidden = config_.actor_hidden;
  const float max_action = config_.max_action;
  const bool no_infos = !config_.infos, sample = config_.sample;
  const double noise = config_.noise, rate = config_.rate, linger_s = config_.linger_s,
               wait_readers_s = config_.wait_readers_s;
  const uint32_t batch = config_.batch, wait_readers = config_.wait_readers, expect_readers = config_.expect_readers;
  CollectorStageResult result;
  try {
    auto task = tasks::Task::make(task_name);
    const std::vector<Segment>& segments = config_.segments;
    std::vector<actors::Policy> policies;
    try {
      for (size_t k = 0; k < segments.size(); ++k) {
        const Segment& seg = segments[k];
        const uint64_t sseed = segment_seed(seed, k);
        if (seg.sample && seg.policy.rfind("actor:", 0) != 0)
          throw PolicyError("sample=1 (--sample) needs an actor:<file> policy, not '" + seg.policy + "'");
        policies.push_back(with_noise(make_policy(seg.policy, *task, sseed, actor_hidden, max_action, seg.sample), *task,
                                      seg.noise, sseed ^ 0xD1B54A32D192ED03ULL));
      }
    } catch (const PolicyError& e) {
      spdlog::error("{}", e.what());
      return {1, {}};
    }
    uint64_t steps = 0;
    for (const Segment& seg : segments) steps += seg.steps;

    data::Dataset dataset(actors::dataset_shape(*task, !no_infos));
    tasks::Episode episode(task);
    tasks::Rng reset_seeds(seed);
    uint64_t episodes = 0;
    double return_sum = 0;
    const auto start = std::chrono::steady_clock::now();
    auto next_report = start + 2s;
    nlohmann::json segment_json = nlohmann::json::array();
    for (size_t k = 0; k < segments.size(); ++k) {
      const Segment& seg = segments[k];
      const uint64_t segment_begin = dataset.size(), segment_end = segment_begin + seg.steps;
      uint64_t segment_episodes = 0;
      double segment_return = 0, segment_min = 0, segment_max = 0;
      while (dataset.size() < segment_end) {
        if (stop) {
          spdlog::error("interrupted after {} of {} transitions; nothing written", dataset.size(), steps);
          return {4, {}};
        }
        const int remaining = static_cast<int>(std::min<uint64_t>(segment_end - dataset.size(), 1u << 30));
        const actors::EpisodeStats stats =
            actors::record_episode(episode, reset_seeds.next_u64(), policies[k], dataset, remaining);
        segment_min = segment_episodes == 0 ? stats.episode_return : std::min(segment_min, stats.episode_return);
        segment_max = segment_episodes == 0 ? stats.episode_return : std::max(segment_max, stats.episode_return);
        ++episodes;
        ++segment_episodes;
        return_sum += stats.episode_return;
        segment_return += stats.episode_return;
        if (std::chrono::steady_clock::now() > next_report) {
          spdlog::info("collected {} of {} transitions ({} episodes, mean return {:.1f})", dataset.size(), steps,
                       episodes, return_sum / double(episodes));
          next_report += 2s;
        }
      }
      // An episode cut off by the segment's end: a time-out, so the next segment starts a new one.
      const size_t last = dataset.size() - 1;
      if (k + 1 < segments.size() && !dataset.terminals[last] && !dataset.timeouts[last]) dataset.timeouts[last] = 1;
      segment_json.push_back({{"spec", seg.describe()},
                              {"first_row", segment_begin},
                              {"steps", seg.steps},
                              {"episodes", segment_episodes},
                              {"mean_episode_return", segment_return / double(segment_episodes)},
                              {"min_episode_return", segment_min},
                              {"max_episode_return", segment_max}});
      if (config_.from_segment_specs) {
        const std::string key = "segments/" + std::to_string(k) + "/";
        dataset.metadata[key + "spec"] = seg.describe();
        dataset.metadata[key + "policy"] = seg.policy;
        if (!seg.name.empty()) dataset.metadata[key + "name"] = seg.name;
        dataset.metadata[key + "first_row"] = static_cast<int64_t>(segment_begin);
        dataset.metadata[key + "steps"] = static_cast<int64_t>(seg.steps);
        dataset.metadata[key + "noise"] = seg.noise;
        dataset.metadata[key + "sample"] = static_cast<int64_t>(seg.sample);
        dataset.metadata[key + "episodes_started"] = static_cast<int64_t>(segment_episodes);
        dataset.metadata[key + "mean_episode_return"] = segment_return / double(segment_episodes);
        dataset.metadata[key + "min_episode_return"] = segment_min;
        dataset.metadata[key + "max_episode_return"] = segment_max;
        spdlog::info("segment {} ({}): {} transitions, {} episodes, mean return {:.1f} (min {:.1f}, max {:.1f})", k,
                     seg.describe(), seg.steps, segment_episodes, segment_return / double(segment_episodes), segment_min,
                     segment_max);
      }
    }
    const double collect_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    spdlog::info("collected {} transitions, {} episodes (mean return {:.2f}) in {:.2f} s ({:.0f} steps/s)",
                 dataset.size(), episodes, return_sum / double(episodes), collect_seconds,
                 double(dataset.size()) / std::max(collect_seconds, 1e-9));
    std::string segments_text;
    for (const Segment& seg : segments) segments_text += (segments_text.empty() ? "" : " ; ") + seg.describe();
    std::string policy_spec = config_.policy;
    if (segments.size() > 1) policy_spec = "segments";
    dataset.metadata["task"] = task->name();
    dataset.metadata["policy"] = policy_spec;
    if (segments.size() > 1 || noise > 0 || sample) dataset.metadata["segment_specs"] = segments_text;
    if (config_.from_segment_specs) dataset.metadata["segment_count"] = static_cast<int64_t>(segments.size());
    dataset.metadata["seed"] = static_cast<int64_t>(seed);
    dataset.metadata["source"] = std::string("hipode-collect");
    dataset.metadata["build"] = runtime::build_description();  // a file of another build has other floats
    dataset.metadata["episodes_started"] = static_cast<int64_t>(episodes);
    dataset.metadata["mean_episode_return"] = return_sum / double(episodes);

    double write_seconds = 0;
    if (!out.empty()) {
      const auto write_start = std::chrono::steady_clock::now();
      data::write_d4rl(out, dataset);
      write_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count();
      spdlog::info("wrote {} rows to {} in {:.2f} s", dataset.size(), out, write_seconds);
    }

    streaming::PublishSummary summary;
    if (!publish.empty()) {
      const streaming::ShardPlan plan = streaming::plan_shard(dataset, 0, 1);
      msg::DatasetDescription description = streaming::describe_dataset(dataset, publish, 1);
      description.task = task->name();
      description.dataset = task->name() + "-" + (policy_spec == "random" || policy_spec == "segments" ? policy_spec : "actor") + "-seed" +
                            std::to_string(seed);
      description.source = "hipode-collect " + (segments.size() > 1 ? "--segment " + segments_text : "--policy " + policy_spec);
      streaming::PublishOptions options;
      options.stream = publish;
      options.writer_name = name;
      options.batch = batch;
      options.rate = rate;
      options.wait_readers = wait_readers;
      options.wait_readers_timeout = std::chrono::milliseconds(int64_t(wait_readers_s * 1000));
      options.expect_readers = expect_readers;
      options.linger = std::chrono::milliseconds(int64_t(linger_s * 1000));
      options.stop = &stop;
      options.on_start = [&](uint64_t transitions, uint64_t) {
        if (on_publishing) on_publishing(transitions);
      };
      summary = streaming::publish_dataset(*participant_, dataset, plan, description, options);
      if (summary.aborted) spdlog::error("stream '{}' ended as aborted: {}", publish, summary.abort_reason);
      else spdlog::info("published {} transitions on stream '{}' in {:.2f} s", summary.transitions, publish, summary.seconds);
      if (expect_readers && summary.complete_readers < expect_readers && !summary.aborted)
        spdlog::error("only {} of {} readers reported the whole stream within {} s (--linger); {}",
                      summary.complete_readers, expect_readers, linger_s, summary.readers);
    }
    {
      nlohmann::json j{{"task", task->name()},
                       {"policy", policy_spec},
                       {"seed", seed},
                       {"transitions", dataset.size()},
                       {"episodes", episodes},
                       {"mean_episode_return", return_sum / double(episodes)},
                       {"collect_seconds", collect_seconds},
                       {"write_seconds", write_seconds},
                       {"out", out},
                       {"stream", publish},
                       {"published", summary.transitions},
                       {"complete_readers", summary.complete_readers},
                       {"aborted", summary.aborted},
                       {"segments", segment_json}};
      result.summary = std::move(j);
    }
    result.exit_code = summary.aborted ? 4 : !publish.empty() && summary.complete_readers < expect_readers ? 3 : 0;
    return result;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return {2, {}};
  }
}

}  // namespace hipode::collect
