// hipode-learn's stage as a class: an offline RL learner fed by the bus or by files. On the bus it
// reads the real stream and any synthetic streams into a mixed replay (each batch a fixed synthetic
// share), starts once enough data arrived, keeps receiving while it trains (learn::TrainingRun),
// evaluates in the MuJoCo task, reports on the bus (hipode/status, hipode/learner_report), drains
// and settles its streams, and writes its run folder. From files it does the same without the bus.
// A learner that starts with every stream complete (or on files) trains in canonical order: the
// same data and seed give the same run. hipode-learn (consumers/learn_main.cpp) only parses its
// options into a LearnerStageConfig and runs this.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bus/bus.hpp"
#include "bus/dims_check.hpp"
#include "bus/status.hpp"
#include "bus/stream.hpp"
#include "learn/mixed_replay.hpp"
#include "learn/training_run.hpp"

namespace hipode::learn {

struct LearnerStageConfig {
  std::string name;                           // on the bus and in reports; "": learn/<algorithm>
  std::string real_stream = "real";
  std::vector<std::string> synthetic_streams;
  std::string real_file;                      // set: train on files, not the bus
  std::vector<std::string> synthetic_files;   // with real_file
  double synthetic_share = 0.1;               // synthetic samples per batch (0 without synthetic data)
  double synthetic_amount = 0;                // keep round(amount x real) synthetic transitions; 0: all
  std::uint64_t min_real = 0;                 // start at this many real transitions; 0: real stream complete
  std::uint64_t min_synthetic = 0;            // and this many synthetic ones, or every synthetic stream done
  std::string task_name;                      // evaluation task; "": the real data's description
  double timeout_s = 300;                     // no real transition by then: error; some: train on them
  double writer_timeout_s = 10;               // a writer silent this long is lost
  double drain_s = 10;                        // after training, receive this long at most until done
  double description_grace_s = 3;             // wait for the real stream's description once its batches are in
  TrainingConfig training;                    // run_dir "": runs/<name>
  std::string vendor;                         // the bus's, for config.json
  std::uint32_t domain_id = 0;

  bool from_files() const { return !real_file.empty(); }
  // Fills the defaults (name, run folder, a zero share without synthetic data) and checks the
  // combination; returns what is wrong, or "" when the configuration can run.
  std::string resolve();
};

struct LearnerStageResult {
  int exit_code = 2;     // 0 trained with every stream complete and clean; 1 trained or interrupted
                         // with a stream incomplete or rejected batches; 2 an error
  nlohmann::json report; // what hipode-learn --json prints
};

class LearnerStage {
 public:
  // `participant`: the bus (nullptr on files); its readers, status and report writers are made
  // here, so a bus error throws before anything waits.
  LearnerStage(LearnerStageConfig config, bus::Participant* participant);
  ~LearnerStage();
  LearnerStage(const LearnerStage&) = delete;
  LearnerStage& operator=(const LearnerStage&) = delete;

  // Receives (or reads), trains, closes the streams and writes the run folder. `stop` (SIGINT,
  // SIGTERM): checkpoint, write the run folder, exit code 1. `on_training` runs as training starts.
  LearnerStageResult run(const std::atomic<bool>& stop, const std::function<void()>& on_training = {});

  const LearnerStageConfig& config() const { return config_; }

 private:
  void admit(std::size_t stream, const msg::TransitionBatch& batch);
  void ensure_replay();
  void poll_all(std::chrono::milliseconds timeout);
  bool synthetic_done() const;
  bool all_done() const;
  std::uint64_t pending_real() const;
  std::uint64_t real_seen() const;
  std::uint64_t synthetic_seen() const;
  std::optional<msg::DatasetDescription> real_description() const;
  nlohmann::json config_json() const;

  void wait_for_data(const std::atomic<bool>& stop);      // the bus: until min_real / min_synthetic
  void set_up();                                           // task, dims, normalizer, learner
  void train(const std::atomic<bool>& stop, const std::function<void()>& on_training);
  void close_streams(const std::atomic<bool>& stop);       // drain, then settle
  void write_run_folder();
  LearnerStageResult finish();                             // final status, log line, report

  LearnerStageConfig config_;
  bus::Participant* participant_;
  std::vector<std::string> streams_;                       // real first, then the synthetic ones
  std::vector<std::unique_ptr<bus::StreamReader>> readers_;
  std::optional<bus::StatusPublisher> status_;
  bus::Writer<msg::LearnerReport> learner_reports_;
  std::optional<msg::LearnerReport> last_report_;  // for its delivery at the end (bus/status.hpp)
  uint32_t matched_at_last_report_ = 0;
  bus::DimsCheck dims_check_;

  // What the run has so far.
  std::optional<MixedReplay> replay_;
  std::optional<msg::DatasetDescription> file_description_;
  std::vector<std::pair<std::size_t, msg::TransitionBatch>> pending_;  // before the real data's dims are known
  std::vector<msg::TransitionBatch> incoming_;
  std::uint64_t received_transitions_ = 0;
  // When the first batch arrived and when every stream was done: the report's receive_seconds.
  std::optional<std::chrono::steady_clock::time_point> first_batch_at_, streams_done_at_;
  std::optional<tasks::TaskId> task_id_;
  std::string normalizer_source_;
  std::optional<TrainingRun> run_;
  TrainingOutcome outcome_;
  std::vector<bus::StreamReport> reports_;
  std::string error_;
  bool interrupted_ = false, trained_ = false, canonical_ = false;
};

}  // namespace hipode::learn
