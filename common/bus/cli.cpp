#include "bus/cli.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

namespace hipode::bus {

void BusOptions::add_to(CLI::App& app) {
  BusConfig defaults;
  try {
    defaults = BusConfig::from_environment();
  } catch (const BusError& e) {
    spdlog::warn("{}; using built-in defaults", e.what());
  }
  vendor = to_string(defaults.vendor);
  domain_id = defaults.domain_id;
  network = to_string(defaults.network);
  qos_dir = defaults.qos_dir;
  security_dir = defaults.security_dir;
  identity = defaults.identity;
  app.add_option("--dds", vendor, "DDS vendor: fastdds or cyclone (env HIPODE_DDS)")
      ->check(CLI::IsMember({"fastdds", "cyclone"}))
      ->capture_default_str();
  app.add_option("--domain", domain_id, "DDS domain id, 0..232 (env HIPODE_DDS_DOMAIN)")
      ->check(CLI::Range(0, 232))
      ->capture_default_str();
  app.add_option("--network", network,
                 "loopback: this host only; any: every interface, multicast discovery; peers=ADDR[,ADDR...]: every "
                 "interface, unicast discovery of those hosts (no multicast; both vendors); "
                 "discovery-server=ADDR:PORT[,...]: Fast DDS client of `fastdds discovery` servers (env HIPODE_DDS_NETWORK)")
      ->check([](const std::string& text) {
        try {
          parse_network(text);
          return std::string();
        } catch (const BusError& e) {
          return std::string(e.what());
        }
      })
      ->capture_default_str();
  app.add_option("--qos-dir", qos_dir, "folder of the QoS files fastdds.xml, cyclone-*.xml/yaml (env HIPODE_QOS_DIR)")
      ->capture_default_str();
  app.add_option("--security", security_dir,
                 "DDS Security: a folder made by deploy/make-security.sh; join only secured participants of its CA "
                 "(env HIPODE_SECURITY)");
  app.add_option("--identity", identity,
                 "identity under --security's identities/ (default: the participant name, '/' as '.'; "
                 "env HIPODE_SECURITY_IDENTITY)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}))
      ->capture_default_str();
}

BusConfig BusOptions::config(const std::string& participant_name) const {
  BusConfig c;
  c.vendor = *parse_vendor(vendor);
  c.domain_id = domain_id;
  c.network = parse_network(network);
  c.qos_dir = qos_dir;
  c.participant_name = participant_name;
  c.security_dir = security_dir;
  c.identity = identity;
  return c;
}

void BusOptions::apply_logging() const {
  auto logger = spdlog::stderr_color_mt("hipode");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(log_level));
  spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
}

void add_wait_for_readers_options(CLI::App& app, uint32_t& readers, double& timeout_s) {
  app.add_option("--wait-readers", readers, "wait for this many matched readers before publishing")->capture_default_str();
  app.add_option("--wait-readers-timeout", timeout_s, "seconds to wait for them")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

void add_expect_readers_options(CLI::App& app, uint32_t& readers, double& linger_s) {
  app.add_option("--expect-readers", readers,
                 "after the end record, wait until this many readers report the whole stream")
      ->capture_default_str();
  app.add_option("--linger", linger_s, "seconds to wait for those readers (answering repair requests)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

void add_rate_option(CLI::App& app, double& batches_per_s, const std::string& name) {
  app.add_option(name, batches_per_s, "batches per second, 0 for as fast as the bus takes them")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

void add_replay_capacity_option(CLI::App& app, std::size_t& batches) {
  app.add_option("--replay-capacity", batches,
                 "published batches kept in memory for repairs (0: all); older ones are made again from the rows")
      ->capture_default_str();
}

void add_writer_timeout_option(CLI::App& app, double& seconds) {
  app.add_option("--writer-timeout", seconds, "seconds of silence after which a writer of an input stream counts as lost")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
}

void add_run_dir_option(CLI::App& app, std::string& dir, const std::string& default_dir) {
  app.add_option("--run-dir", dir,
                 "run folder: checkpoint, logs, diagnostics and plots; the same command on it resumes (default " +
                     default_dir + ")");
}

}  // namespace hipode::bus
