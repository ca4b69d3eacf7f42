// hipode-record: subscribes to one or more transition streams and writes every accepted
// transition to a D4RL-format HDF5 file (consumers/README.md). The stage is record::RecorderStage
// (consumers/record/recorder_stage.hpp); this file parses its options and runs it.
// Exit code: 0 every stream complete with no rejected batch, 1 otherwise (the file then holds
// what arrived and the report says what is missing), 2 error (e.g. the file cannot be written).
#include <spdlog/spdlog.h>

#include <atomic>
#include <iostream>

#include "bus/cli.hpp"
#include "record/recorder_stage.hpp"
#include "runtime/announce.hpp"
#include "runtime/process_setup.hpp"

using namespace hipode;

int main(int argc, char** argv) {
  runtime::prepare_process(argc, argv);
  CLI::App app{
      "Record transition streams to a D4RL-format HDF5 file and check their accounting.\n"
      "Exits 0 only if every stream is complete with no rejected batch; otherwise writes what arrived, "
      "prints the report and exits 1."};
  bus::BusOptions bus_options;
  bus_options.add_to(app);
  record::RecorderStageConfig c;
  bool json = false;
  app.add_option("--stream", c.streams, "stream to record; repeat for several (--stream real --stream synthetic)")
      ->capture_default_str();
  app.add_option("--out,-o", c.out, "HDF5 file to write (overwritten)")->required();
  app.add_option("--name", c.name, "this reader's name in writers' reports")->capture_default_str();
  app.add_option("--writers", c.writers, "writers (shards) to expect per stream (0: from the stream's description)")
      ->capture_default_str();
  app.add_option("--obs-dim", c.obs_dim, "expected observation dimension (0: from the description)")->capture_default_str();
  app.add_option("--action-dim", c.action_dim, "expected action dimension (0: from the description)")
      ->capture_default_str();
  app.add_option("--timeout", c.timeout_s, "give up after this many seconds and write what arrived")->capture_default_str();
  bus::add_writer_timeout_option(app, c.writer_timeout_s);
  app.add_option("--description-grace", c.description_grace_s,
                 "seconds to wait for a stream's description once its batches are all in (0: do not wait)")
      ->capture_default_str();
  app.add_flag("--json", json, "print the report as JSON on stdout");
  CLI11_PARSE(app, argc, argv);
  bus_options.apply_logging();
  if (const std::string problem = c.resolve(); !problem.empty()) {
    spdlog::error("{}", problem);
    return 2;
  }
  std::unique_ptr<bus::Participant> participant;
  try {
    participant = bus::make_participant(bus_options.config(c.name));
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
  // Never set: a signal ends the process as it always has (the stage's `stop` is for in-process use).
  const std::atomic<bool> never{false};
  const record::RecorderStageResult result =
      record::RecorderStage(c, *participant).run(never, [&] { runtime::announce(json, "ready"); });
  if (json && !result.report.is_null()) std::cout << result.report.dump() << std::endl;
  return result.exit_code;
}
