// Command-line options every hipode executable shares: which DDS vendor, which
// domain, which network, where the QoS files are, DDS Security. Defaults come from the
// environment (HIPODE_DDS, HIPODE_DDS_DOMAIN, HIPODE_DDS_NETWORK, HIPODE_QOS_DIR, HIPODE_SECURITY,
// HIPODE_SECURITY_IDENTITY).
#pragma once

#include <CLI/CLI.hpp>

#include <cstddef>
#include <cstdint>
#include <string>

#include "bus/bus.hpp"

namespace hipode::bus {

struct BusOptions {
  std::string vendor;
  uint32_t domain_id = 0;
  std::string network;
  std::string qos_dir;
  std::string security_dir;
  std::string identity;
  std::string log_level = "info";

  // Registers --dds, --domain, --network, --qos-dir, --security, --identity and --log-level.
  void add_to(CLI::App& app);
  // The configuration these options name; throws CLI::ValidationError style messages as BusError.
  BusConfig config(const std::string& participant_name) const;
  // Applies --log-level to spdlog (logs go to stderr).
  void apply_logging() const;
};

// The options of executables that publish or read accounted streams (bus/stream.hpp), worded once
// for all of them. Each binds the caller's variables; their values are the defaults --help shows.

// --wait-readers N, --wait-readers-timeout S: before publishing, wait for N matched readers.
void add_wait_for_readers_options(CLI::App& app, uint32_t& readers, double& timeout_s);
// --expect-readers N, --linger S: after the end record, keep answering repair requests until N
// readers report the whole stream, at most S seconds.
void add_expect_readers_options(CLI::App& app, uint32_t& readers, double& linger_s);
// `name` (--rate): batches per second, 0 for as fast as the bus takes them.
void add_rate_option(CLI::App& app, double& batches_per_s, const std::string& name = "--rate");
// --replay-capacity N: published batches kept in memory for repairs (0: all); older ones are made
// again from the rows they came from.
void add_replay_capacity_option(CLI::App& app, std::size_t& batches);
// --writer-timeout S: seconds of silence after which a writer of an input stream counts as lost.
void add_writer_timeout_option(CLI::App& app, double& seconds);

// --run-dir DIR of a stage that trains (hipode-learn, hipode-augment): its checkpoint, logs,
// diagnostics and plots; the same command on the same folder resumes. `default_dir` is said in
// --help (the stage fills it in when the option is not given).
void add_run_dir_option(CLI::App& app, std::string& dir, const std::string& default_dir);

}  // namespace hipode::bus
