#include "bus/bus.hpp"

#include <cstdlib>
#include <sstream>

#ifndef HIPODE_DEFAULT_QOS_DIR
#define HIPODE_DEFAULT_QOS_DIR "deploy/qos"
#endif

namespace hipode::bus {

const char* to_string(Vendor vendor) { return vendor == Vendor::FastDDS ? "fastdds" : "cyclone"; }
const char* to_string(Network network) { return network == Network::Loopback ? "loopback" : "any"; }

std::optional<Vendor> parse_vendor(std::string_view text) {
  if (text == "fastdds" || text == "fast") return Vendor::FastDDS;
  if (text == "cyclone" || text == "cyclonedds") return Vendor::Cyclone;
  return std::nullopt;
}

std::optional<Network> parse_network(std::string_view text) {
  if (text == "loopback" || text == "lo") return Network::Loopback;
  if (text == "any") return Network::Any;
  return std::nullopt;
}

BusConfig BusConfig::from_environment() {
  BusConfig config;
  if (const char* v = std::getenv("HIPODE_DDS"); v && *v) {
    auto vendor = parse_vendor(v);
    if (!vendor) throw BusError(std::string("HIPODE_DDS='") + v + "' is not fastdds or cyclone");
    config.vendor = *vendor;
  }
  if (const char* v = std::getenv("HIPODE_DDS_DOMAIN"); v && *v) {
    char* end = nullptr;
    const long id = std::strtol(v, &end, 10);
    if (*end != '\0' || id < 0 || id > 232) throw BusError(std::string("HIPODE_DDS_DOMAIN='") + v + "' is not 0..232");
    config.domain_id = static_cast<uint32_t>(id);
  }
  if (const char* v = std::getenv("HIPODE_DDS_NETWORK"); v && *v) {
    auto network = parse_network(v);
    if (!network) throw BusError(std::string("HIPODE_DDS_NETWORK='") + v + "' is not loopback or any");
    config.network = *network;
  }
  const char* dir = std::getenv("HIPODE_QOS_DIR");
  config.qos_dir = dir && *dir ? dir : HIPODE_DEFAULT_QOS_DIR;
  if (const char* v = std::getenv("HIPODE_SECURITY")) config.security_dir = v;
  if (const char* v = std::getenv("HIPODE_SECURITY_IDENTITY")) config.identity = v;
  return config;
}

std::string BusConfig::describe() const {
  std::ostringstream s;
  s << to_string(vendor) << " domain " << domain_id << " (" << to_string(network) << ")";
  if (!security_dir.empty()) s << " secured";
  return s.str();
}

std::unique_ptr<Participant> make_participant(const BusConfig& config) {
  return config.vendor == Vendor::FastDDS ? make_fastdds_participant(config) : make_cyclone_participant(config);
}

}  // namespace hipode::bus

namespace hipode::msg {

const char* to_string(Origin origin) { return origin == Origin::Real ? "real" : "synthetic"; }
const char* to_string(StreamStatus status) { return status == StreamStatus::Complete ? "complete" : "aborted"; }
const char* to_string(ComponentState state) {
  switch (state) {
    case ComponentState::Starting: return "starting";
    case ComponentState::Running: return "running";
    case ComponentState::Done: return "done";
    case ComponentState::Failed: return "failed";
  }
  return "?";
}

void TransitionBatch::resize(uint32_t n, uint32_t obs_dimension, uint32_t action_dimension) {
  count = n;
  obs_dim = obs_dimension;
  action_dim = action_dimension;
  obs.resize(size_t{n} * obs_dim);
  actions.resize(size_t{n} * action_dim);
  rewards.resize(n);
  next_obs.resize(size_t{n} * obs_dim);
  terminals.resize(n);
  timeouts.resize(n);
  episode_ids.resize(n);
  step_ids.resize(n);
}

size_t TransitionBatch::payload_bytes() const {
  return (obs.size() + actions.size() + rewards.size() + next_obs.size()) * sizeof(float) + terminals.size() +
         timeouts.size() + episode_ids.size() * sizeof(int64_t) + step_ids.size() * sizeof(int32_t);
}

}  // namespace hipode::msg
