#include "stage/augmenter_stage.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <thread>
#include <utility>

#include "bus/stream.hpp"
#include "data/d4rl_hdf5.hpp"
#include "data/row_provenance.hpp"
#include "fidelity/fidelity.hpp"
#include "hipode/task_model.hpp"
#include "method_support.hpp"
#include "runtime/build_info.hpp"
#include "streaming/dataset_stream.hpp"
#include "tasks/task.hpp"

namespace hipode::augment {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

// The shard's real data with each row's provenance.
struct ShardData {
  nn::TransitionDataset data;
  std::vector<int64_t> episode_ids;
  std::vector<int32_t> step_ids;
  std::vector<uint8_t> timeouts;
  uint64_t received = 0;  // transitions seen on the input, all shards
  std::string task, dataset_name;
  std::optional<msg::DatasetDescription> description;
  nlohmann::json input_report;
  bool complete = true;
};

// The synthetic rows as one table, the file's and the stream's: the rows in generation order, and
// the plan a writer publishes them by (every row in order, with the episode and step of the real
// row it started from). `ready` once both are complete: the writer's repairs read them from then on.
struct SyntheticTable {
  data::Dataset rows;
  streaming::ShardPlan plan;
  std::atomic<bool> ready{false};
};

void fill_synthetic_table(const SyntheticBatch& synth, const ShardData& input, uint32_t shard, uint32_t shards,
                          SyntheticTable& table) {
  const size_t count = synth.data.size(), od = size_t(input.data.obs_dim), ad = size_t(input.data.act_dim);
  data::Dataset& out = table.rows;
  out = count ? streaming::table_of(synth.data) : data::Dataset(data::DatasetShape{od, ad, 0, 0});
  streaming::ShardPlan& plan = table.plan;
  plan.shard = shard;
  plan.shards = shards;
  plan.rows.resize(count);
  plan.episode_ids.resize(count);
  plan.step_ids.resize(count);
  plan.episodes = 0;
  for (size_t i = 0; i < count; ++i) {
    // Each synthetic transition (or rollout) is its own episode.
    const bool last = i + 1 == count || synth.step[i + 1] == 0;
    out.timeouts[i] = !out.terminals[i] && last;
    plan.rows[i] = i;
    plan.episode_ids[i] = input.episode_ids[synth.source_index[i]];
    plan.step_ids[i] = input.step_ids[synth.source_index[i]] + synth.step[i];
    plan.episodes += synth.step[i] == 0;
  }
  table.ready.store(true, std::memory_order_release);
}

ShardData read_file_shard(const std::string& path, uint32_t shard, uint32_t shards) {
  const data::Dataset file = data::read_d4rl(path);
  const streaming::ShardPlan plan = streaming::plan_shard(file, shard, shards);
  ShardData out;
  streaming::append_rows(file, plan, out.data);
  out.episode_ids = plan.episode_ids;
  out.step_ids = plan.step_ids;
  out.timeouts.reserve(plan.size());
  for (const uint64_t r : plan.rows) out.timeouts.push_back(file.timeouts[r] != 0 ? 1 : 0);
  out.received = file.size();
  out.task = streaming::task_from_metadata(file);
  out.dataset_name = fs::path(path).stem().string();
  out.input_report = {{"file", path}, {"rows", file.size()}, {"episodes", data::segment_episodes(file).size()}};
  return out;
}

ShardData receive_stream_shard(bus::Participant& participant, const std::string& stream, const std::string& name,
                               uint32_t shard, uint32_t shards, uint32_t writers, double timeout_s,
                               double writer_timeout_s, bus::StatusPublisher& status, const std::atomic<bool>& stop,
                               const std::function<void()>& on_ready) {
  bus::StreamReaderOptions options;
  options.stream = stream;
  options.reader_name = name;
  options.expected_writers = writers;
  options.writer_timeout = std::chrono::milliseconds(int64_t(writer_timeout_s * 1000));
  bus::StreamReader reader(participant, options);
  if (on_ready) on_ready();
  spdlog::info("receiving stream '{}' (keeping episodes with id % {} == {})", stream, shards, shard);
  // Ordered by (writer name, seq) so the shard's data, and so its checkpoint, depend neither on arrival
  // order nor on a restarted producer (a name's seqs are one stream, docs/bus.md).
  std::map<std::pair<std::string, uint64_t>, msg::TransitionBatch> batches;
  std::vector<msg::TransitionBatch> got;
  uint64_t received = 0;
  const auto start = Clock::now();
  auto next_log = start + 3s;
  while (!reader.done() && !stop) {
    got.clear();
    reader.poll(got, 50ms);
    for (auto& b : got) {
      received += b.count;
      batches.emplace(std::pair{b.writer_name, b.seq}, std::move(b));
    }
    status.running(fmt::format("receiving '{}': {} transitions", stream, received), received, 0);
    if (Clock::now() > next_log) {
      spdlog::info("{}", reader.report().summary());
      next_log += 3s;
    }
    if (Clock::now() - start > std::chrono::milliseconds(int64_t(timeout_s * 1000))) {
      spdlog::error("stream '{}' not complete after {} s (--input-timeout); learning from what arrived", stream, timeout_s);
      break;
    }
  }
  // Its writers linger until they hear this reader is complete, and it stops polling to train: wait
  // as bus::settle_all does (a cut link can hold the notice up for seconds).
  if (reader.done() && !reader.settle(options.writer_timeout + 5s))
    spdlog::warn("not every writer of '{}' acknowledged this reader's completion", stream);
  ShardData out;
  out.received = received;
  out.description = reader.description();
  const bus::StreamReport report = reader.report();
  out.input_report = report.to_json();
  out.complete = report.complete;
  spdlog::info("{}", report.summary());
  if (out.description) {
    out.task = out.description->task;
    out.dataset_name = out.description->dataset;
  }
  for (const auto& [key, b] : batches) {
    if (out.data.obs_dim == 0) {
      out.data.obs_dim = int(b.obs_dim);
      out.data.act_dim = int(b.action_dim);
    }
    if (int(b.obs_dim) != out.data.obs_dim || int(b.action_dim) != out.data.act_dim)
      throw std::runtime_error(fmt::format("stream '{}' writer '{}' batch {}: dims {}/{} differ from {}/{}", stream,
                                           b.writer_name, b.seq, b.obs_dim, b.action_dim, out.data.obs_dim,
                                           out.data.act_dim));
    for (uint32_t i = 0; i < b.count; ++i) {
      if (uint64_t(b.episode_ids[i]) % shards != shard) continue;
      streaming::append_batch_row(b, i, out.data);
      out.timeouts.push_back(b.timeouts[i] != 0 ? 1 : 0);
      out.episode_ids.push_back(b.episode_ids[i]);
      out.step_ids.push_back(b.step_ids[i]);
    }
  }
  return out;
}

// The synthetic transitions against the true simulator, on up to 20000 evenly spaced ones, beside
// as many of the shard's real transitions: those measure about 0, the measurement's own residual.
// Errors in std units of the real shard's observations (estimated on 20000 of its rows).
nlohmann::json fidelity_json(const std::shared_ptr<const tasks::Task>& task, const nn::TransitionDataset& real,
                             const nn::TransitionDataset& synthetic) {
  constexpr size_t kRows = 20000;
  const data::Dataset real_rows = streaming::table_of(real, fidelity::evenly_spaced_rows(real.size(), kRows));
  const data::Dataset synthetic_rows =
      streaming::table_of(synthetic, fidelity::evenly_spaced_rows(synthetic.size(), kRows));
  const std::vector<float> real_std = fidelity::observation_std(real_rows);
  const fidelity::FidelityReport s = fidelity::measure_fidelity(task, synthetic_rows, real_std, 0);
  const fidelity::FidelityReport r = fidelity::measure_fidelity(task, real_rows, real_std, synthetic_rows.size());
  spdlog::info("fidelity against the simulator, {} synthetic / {} real rows: state error median {:.4g} / {:.4g} std, "
               "reward mean abs error {:.4g} / {:.4g}, false terminals {} / {}, missed {} / {} ({:.1f} s)",
               s.rows_measured, r.rows_measured, s.restorable.state_error_median, r.restorable.state_error_median,
               s.restorable.reward_mean_abs_error, r.restorable.reward_mean_abs_error,
               s.restorable.rule_on_true_next.false_terminals, r.restorable.rule_on_true_next.false_terminals,
               s.restorable.rule_on_true_next.missed_terminals, r.restorable.rule_on_true_next.missed_terminals,
               s.seconds + r.seconds);
  return {{"synthetic", s.to_json()}, {"real", r.to_json()}};
}

}  // namespace

std::string AugmenterStageConfig::resolve() {
  if (!is_registered_method(method)) return fmt::format("unknown method '{}' ({})", method, method_names());
  if (shard >= shards) return fmt::format("--shard {} must be below --shards {}", shard, shards);
  if (name.empty()) name = fmt::format("augment/shard{}", shard);
  if (run_dir.empty()) run_dir = fmt::format("runs/augment/shard{}", shard);
  if (!offline() && out_stream.empty()) out_stream = "synthetic";
  if (offline() && publish_offline && out_stream.empty()) out_stream = "synthetic";
  if (offline() && !publish_offline) out_stream.clear();
  if (offline() && out_file.empty() && out_stream.empty())
    return "offline mode writes nothing: give --out-file FILE (and/or --publish-offline)";
  return "";
}

AugmenterStage::AugmenterStage(AugmenterStageConfig config, bus::Participant* participant)
    : config_(std::move(config)), participant_(participant) {
  if (config_.needs_bus() && !participant_)
    throw std::invalid_argument("AugmenterStage: reading or publishing a stream needs a bus participant");
  if (participant_) {
    status_ = std::make_unique<bus::StatusPublisher>(*participant_, config_.name, "augmenter");
    std::vector<std::string> reads, writes;
    if (!config_.offline()) reads.push_back(config_.in_stream);
    if (!config_.out_stream.empty()) writes.push_back(config_.out_stream);
    status_->set_streams(reads, writes);
  }
}

AugmenterStage::~AugmenterStage() = default;

void AugmenterStage::report_status(const std::string& detail, std::uint64_t in, std::uint64_t out) {
  if (status_) status_->running(detail, in, out);
}

AugmenterStageResult AugmenterStage::run(const std::atomic<bool>& stop, const std::function<void()>& on_ready) {
  try {
    return run_stages(stop, on_ready);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    if (status_) status_->failed(e.what());
    return {2, {}};
  }
}

AugmenterStageResult AugmenterStage::run_stages(const std::atomic<bool>& stop, const std::function<void()>& on_ready) {
  // The names of hipode-augment's options, so each step below reads as the options say.
  const MethodOptions& c = config_.options;
  const std::string &in_file = config_.in_file, &in_stream = config_.in_stream, &out_stream = config_.out_stream,
                    &out_file = config_.out_file, &run_dir = config_.run_dir, &name = config_.name,
                    &task_name = config_.task_name;
  const uint32_t shard = config_.shard, shards = config_.shards, input_writers = config_.input_writers,
                 batch = config_.batch, expect_readers = config_.expect_readers;
  int64_t checkpoint_every = config_.checkpoint_every;
  const double input_timeout_s = config_.input_timeout_s, writer_timeout_s = config_.writer_timeout_s,
               linger_s = config_.linger_s, publish_rate = config_.publish_rate;
  const bool offline = config_.offline(), fresh = config_.fresh;
  bus::Participant* participant = participant_;
  bus::StatusPublisher* status = status_.get();
  fs::create_directories(run_dir);
  const fs::path dir(run_dir);

  // ---- 1. the shard's data ----
  ShardData input = offline ? read_file_shard(in_file, shard, shards)
                            : receive_stream_shard(*participant, in_stream, name, shard, shards, input_writers,
                                                   input_timeout_s, writer_timeout_s, *status, stop, on_ready);
  if (offline && on_ready) on_ready();
  if (stop) throw std::runtime_error("interrupted while receiving the input");
  size_t shard_episodes = 0;
  for (size_t i = 0; i < input.episode_ids.size(); ++i)
    shard_episodes += i == 0 || input.episode_ids[i] != input.episode_ids[i - 1];
  spdlog::info("shard {}/{}: {} of {} transitions ({} episodes)", shard, shards, input.data.size(), input.received,
               shard_episodes);
  if (input.data.size() == 0)
    throw std::runtime_error(fmt::format("shard {} of {} received no transitions{}", shard, shards,
                                         input.received ? " (all episodes belong to other shards)" : ""));
  if (!task_name.empty()) input.task = task_name;
  TrueModel true_model;
  std::shared_ptr<const tasks::Task> task;
  if (!input.task.empty()) {
    try {
      task = tasks::Task::make(input.task);
      true_model = augment::task_true_model(*task);
    } catch (const std::exception& e) {
      spdlog::warn("task '{}' is not one of ours ({}); --reward/--termination task unavailable", input.task, e.what());
    }
  }
  if ((c.reward == augment::Source::kTask || c.termination == augment::Source::kTask) && !task)
    throw std::runtime_error("--reward/--termination task needs a known task: give --task (hopper, halfcheetah, walker2d)");

  // ---- 2. models: resume or start ----
  const std::unique_ptr<SyntheticMethod> method = make_method(config_.method, c, input.data, true_model);
  SyntheticMethod& aug = *method;
  const fs::path ckpt = dir / "augmenter.ckpt";
  const fs::path losses_path = dir / "losses.jsonl";
  std::vector<MethodLog> history;
  int64_t resumed_from = 0;
  if (fs::exists(ckpt) && !fresh) {
    aug.load(ckpt.string());
    resumed_from = aug.step();
    spdlog::info("resumed from {} at step {}", ckpt.string(), resumed_from);
    // Keep the loss lines up to the checkpoint (a killed run may have written later ones).
    std::ifstream old(losses_path);
    std::string line;
    while (std::getline(old, line)) {
      const auto j = nlohmann::json::parse(line, nullptr, false);
      if (j.is_discarded() || !j.is_object() || j.value("step", int64_t(0)) > resumed_from) continue;
      history.push_back(MethodLog::from_json(j));
    }
  } else if (fresh) {
    fs::remove(ckpt);
  }
  {
    std::ofstream f(losses_path, std::ios::trunc);
    for (const auto& l : history) f << l.to_json().dump() << "\n";
  }
  std::ofstream losses(losses_path, std::ios::app);
  {
    nlohmann::json cfg{{"config", aug.config_json()}, {"shard", shard}, {"shards", shards},
                       {"input", offline ? in_file : in_stream}, {"task", input.task},
                       {"config_hash", fmt::format("{:016x}", aug.config_hash())}};
    std::ofstream(dir / "config.json") << cfg.dump(2) << "\n";
  }

  // Who makes this stream: the id's step is the one training ends at (a checkpoint past
  // --train-steps is not trained back).
  const std::string generator_id =
      fmt::format("hipode-augment/{}/shard{}of{}/step{}/cfg{:08x}", aug.name(), shard, shards,
                  std::max(aug.step(), aug.train_steps()), uint32_t(aug.config_hash()));
  const int od = input.data.obs_dim, ad = input.data.act_dim;
  // The synthetic rows once generated: one table for the file and the stream, from which the
  // writer also makes batches again for repairs (so it keeps only recent ones in memory).
  SyntheticTable table;
  streaming::PublishOptions publish;
  publish.stream = out_stream;
  publish.writer_name = name;
  publish.origin = msg::Origin::Synthetic;
  publish.generator_id = generator_id;
  publish.batch = batch;
  publish.rate = publish_rate;
  publish.expect_readers = expect_readers;
  publish.linger = std::chrono::milliseconds(int64_t(linger_s * 1000));
  publish.stop = &stop;
  publish.replay_capacity = config_.replay_capacity;
  // The output stream exists from here on, before training: its heartbeats tell readers this
  // shard is coming. Without them a reader that had every other shard's stream, and saw those
  // shards go away, took this one (silent while it trained) for a shard that never starts, and
  // began with part of the synthetic data (docs/bus.md, "Accounted streams").
  std::unique_ptr<bus::StreamWriter> writer;
  if (!out_stream.empty()) {
    bus::StreamWriterOptions wo = streaming::shard_writer_options(publish, uint32_t(od), uint32_t(ad));
    wo.drop_first_send = config_.drop_first_send;
    wo.regenerate = [&table](uint64_t first, uint32_t count, msg::TransitionBatch& b) {
      if (!table.ready.load(std::memory_order_acquire) || first + count > table.plan.size()) return false;
      streaming::fill_batch(table.rows, table.plan, first, count, b);
      return true;
    };
    writer = std::make_unique<bus::StreamWriter>(*participant, wo);
    msg::DatasetDescription desc;
    desc.stream = out_stream;
    desc.task = input.task;
    desc.dataset = input.dataset_name + "-synthetic";
    desc.source = "hipode-augment";
    desc.obs_dim = uint32_t(od);
    desc.action_dim = uint32_t(ad);
    desc.transition_count = 0;  // shards describe one stream; each one's count is in its end record
    desc.writer_count = shards;
    if (input.description) {
      desc.obs_mean = input.description->obs_mean;
      desc.obs_std = input.description->obs_std;
    }
    writer->describe(desc);
  }
  // An error from here on ends the stream as aborted (readers stop waiting for it) as it propagates.
  struct AbortOnError {
    bus::StreamWriter* writer;
    bool armed = true;
    ~AbortOnError() {
      if (writer && armed && std::uncaught_exceptions() > 0) {
        try {
          writer->finish(msg::StreamStatus::Aborted, "the augmenter failed (see its log)");
        } catch (...) {
        }
      }
    }
  } abort_on_error{writer.get()};

  // ---- 3. training ----
  const auto train_start = Clock::now();
  auto next_log = train_start + 5s;
  size_t logged = 0;
  const int log_every = aug.log_every();
  if (checkpoint_every > 0 && checkpoint_every % log_every) checkpoint_every += log_every - checkpoint_every % log_every;
  while (!aug.trained() && !stop) {
    aug.train_step();
    for (; logged < aug.history().size(); ++logged) {
      history.push_back(aug.history()[logged]);
      losses << aug.history()[logged].to_json().dump() << "\n";
    }
    const int64_t s = aug.step();
    if (checkpoint_every > 0 && s % checkpoint_every == 0) {
      losses.flush();
      aug.save(ckpt.string());
    }
    if ((s & 15) == 0) {
      // The last averages, by the method's names: "cvae_recon 0.0881 | value_loss 1.93e+04 | ...".
      std::string figures;
      if (!history.empty())
        for (const auto& [k, v] : history.back().values) figures += fmt::format("{}{} {:.4g}", figures.empty() ? "" : " | ", k, v);
      if (status) {
        status->set_metric("train_step", double(s));
        status->set_metric("train_steps", double(aug.train_steps()));
      }
      report_status(fmt::format("training {}/{}", s, aug.train_steps()), input.received, 0);
      if (Clock::now() > next_log) {
        const double secs = std::chrono::duration<double>(Clock::now() - train_start).count();
        spdlog::info("step {}/{} ({:.0f} steps/s): {}", s, aug.train_steps(), (s - resumed_from) / secs, figures);
        next_log += 5s;
      }
    }
  }
  losses.flush();
  if (status) status->set_metric("train_step", double(aug.step()));
  const double train_seconds = std::chrono::duration<double>(Clock::now() - train_start).count();
  aug.save(ckpt.string());
  if (stop) {
    spdlog::warn("interrupted at step {}; checkpoint {} kept: run again with the same options to resume", aug.step(),
                 ckpt.string());
    if (status) status->failed(fmt::format("interrupted at step {} (checkpoint kept)", aug.step()));
    if (writer) writer->finish(msg::StreamStatus::Aborted, "interrupted while training (checkpoint kept)");
    return {1, {}};
  }

  // ---- 4. generation ----
  report_status("generating", input.received, 0);
  const auto gen_start = Clock::now();
  aug.calibrate();
  SyntheticBatch synth;
  const size_t n = input.data.size();
  for (size_t first = 0; first < n && !stop; first += 16384) {
    aug.generate(first, std::min<size_t>(16384, n - first), synth);
    report_status(fmt::format("generating: {} of {} states, {} accepted", std::min(n, first + 16384), n,
                              synth.data.size()),
                  input.received, 0);
    if (config_.on_generating) config_.on_generating(std::min(n, first + 16384), n);
  }
  if (stop) {
    // Stopped part-way: what was made is a prefix of the data, not the data. Nothing is written; the
    // trained checkpoint makes the same transitions from the start on the next run.
    spdlog::warn("interrupted while generating; nothing written, checkpoint {} kept: run again with the same options "
                 "to generate from the trained models",
                 ckpt.string());
    if (status) status->failed("interrupted while generating (checkpoint kept)");
    if (writer) writer->finish(msg::StreamStatus::Aborted, "interrupted while generating (checkpoint kept)");
    return {1, {}};
  }
  const double gen_seconds = std::chrono::duration<double>(Clock::now() - gen_start).count();
  nlohmann::json diag = aug.diagnostics();
  if (status)
    for (const char* figure : {"candidates", "accepted", "rejected", "acceptance_rate", "value_lift"})
      if (diag.contains(figure) && diag[figure].is_number()) status->set_metric(figure, diag[figure].get<double>());
  spdlog::info("generated {} synthetic transitions from {} states in {:.1f} s: {}", synth.data.size(), n, gen_seconds,
               aug.summary());

  // ---- 5. outputs ----
  const size_t count = synth.data.size();
  fill_synthetic_table(synth, input, shard, shards, table);
  if (!out_file.empty()) {
    data::Dataset& out = table.rows;
    out.metadata["source"] = std::string("hipode-augment");
    out.metadata["build"] = runtime::build_description();
    out.metadata["task"] = input.task;
    out.metadata["dataset"] = input.dataset_name + "-synthetic";
    out.metadata["generator_id"] = generator_id;
    out.metadata["augment/config"] = aug.config_json().dump();
    out.metadata["augment/shard"] = int64_t(shard);
    out.metadata["augment/shards"] = int64_t(shards);
    data::write_d4rl(out_file, out);
    data::RowProvenance prov;
    prov.origin.assign(count, int8_t(msg::Origin::Synthetic));
    prov.episode_id = table.plan.episode_ids;
    prov.step_id = table.plan.step_ids;
    prov.writer.assign(count, int32_t(shard));
    data::write_row_provenance(out_file, prov);
    spdlog::info("wrote {} synthetic transitions to {}", count, out_file);
  }

  uint64_t published = 0, batches_published = 0, replay_requests = 0, batches_resent = 0;
  size_t complete_readers = 0;
  bool readers_ok = true;
  if (writer) {
    publish.on_progress = [&](uint64_t done) {
      report_status(fmt::format("publishing '{}': {}/{}", out_stream, done, count), input.received, done);
    };
    publish.on_finished = [&](const streaming::PublishSummary& s) {
      spdlog::info("published {} synthetic transitions in {} batches on '{}'", s.transitions, s.batches, out_stream);
      if (expect_readers && !s.aborted)
        report_status(fmt::format("published {}; waiting for {} reader(s)", s.transitions, expect_readers),
                      input.received, s.transitions);
    };
    abort_on_error.armed = false;  // publish_rows ends the stream as aborted itself, on a stop or an error
    const streaming::PublishSummary summary = streaming::publish_rows(*writer, table.rows, table.plan, publish);
    if (summary.aborted) throw std::runtime_error("interrupted while publishing");
    published = summary.transitions;
    batches_published = summary.batches;
    replay_requests = summary.replay_requests;
    batches_resent = summary.batches_resent;
    if (expect_readers) {
      complete_readers = summary.complete_readers;
      readers_ok = complete_readers >= expect_readers;
      if (!readers_ok)
        spdlog::error("only {} of {} readers received the whole synthetic stream within {} s (--linger); {}",
                      complete_readers, expect_readers, linger_s, summary.readers);
    }
  }

  // ---- 6. diagnostics ----
  // The method's figures (diag, above) and the stage's.
  const nlohmann::json stage_figures{
      {"name", name},
      {"shard", shard},
      {"shards", shards},
      {"method", aug.name()},
      {"vendor", participant ? std::string(bus::to_string(participant->vendor())) : std::string("-")},
      {"real_received", input.received},
      {"shard_transitions", input.data.size()},
      {"train_steps", aug.step()},
      {"resumed_from", resumed_from},
      {"train_seconds", train_seconds},
      {"train_steps_per_s", train_seconds > 0 ? (aug.step() - resumed_from) / train_seconds : 0.0},
      {"generate_seconds", gen_seconds},
      {"synthetic_per_s", gen_seconds > 0 ? count / gen_seconds : 0.0},
      {"synthetic", count},
      {"synthetic_published", published},
      {"batches_published", batches_published},
      {"replay_requests", replay_requests},
      {"batches_resent", batches_resent},
      {"complete_readers", complete_readers},
      {"generator_id", generator_id},
      {"task", input.task},
      {"run_dir", run_dir},
      {"out_file", out_file},
      {"input_complete", input.complete},
      {"input", input.input_report}};
  diag.update(stage_figures);
  for (auto& [k, v] : diag.items())
    if (v.is_number_float() && !std::isfinite(v.get<double>())) v = nullptr;
  if (task && count > 0) {
    // A diagnostic: data that does not fit the task it names costs these figures, not the run.
    try {
      diag["fidelity"] = fidelity_json(task, input.data, synth.data);
    } catch (const std::invalid_argument& e) {
      spdlog::warn("fidelity not measured: {}", e.what());
    }
  }
  std::ofstream(dir / "diagnostics.json") << diag.dump(2) << "\n";
  const std::string title =
      fmt::format("{} {} shard {}/{}", input.task.empty() ? "data" : input.task, aug.name(), shard, shards);
  aug.write_plots(dir.string(), history, title);
  spdlog::info("diagnostics and plots in {}", run_dir);

  const bool ok = input.complete && readers_ok;
  if (status) {
    const std::string detail = fmt::format("{}, published {}", aug.summary(), published);
    if (ok)
      status->done(detail, input.received, published);
    else
      status->update(msg::ComponentState::Failed, detail + (input.complete ? ", readers missing" : ", input incomplete"),
                     input.received, published, true);
  }
  return {ok ? 0 : 1, diag};
}

}  // namespace hipode::augment
