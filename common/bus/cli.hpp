// Command-line options every hipode executable shares: which DDS vendor, which
// domain, which network, where the QoS files are, DDS Security. Defaults come from the
// environment (HIPODE_DDS, HIPODE_DDS_DOMAIN, HIPODE_DDS_NETWORK, HIPODE_QOS_DIR, HIPODE_SECURITY,
// HIPODE_SECURITY_IDENTITY).
#pragma once

#include <CLI/CLI.hpp>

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

}  // namespace hipode::bus
