#include "bus/bus.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <sys/socket.h>

#include <spdlog/spdlog.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>

#ifndef HIPODE_DEFAULT_QOS_DIR
#define HIPODE_DEFAULT_QOS_DIR "deploy/qos"
#endif

namespace hipode::bus {

const char* to_string(Vendor vendor) {
  switch (vendor) {
    case Vendor::FastDDS: return "fastdds";
    case Vendor::Cyclone: return "cyclone";
    case Vendor::InProcess: return "inprocess";
  }
  return "?";
}
const char* to_string(Network network) {
  switch (network) {
    case Network::Loopback: return "loopback";
    case Network::Any: return "any";
    case Network::Peers: return "peers";
    case Network::DiscoveryServer: return "discovery-server";
  }
  return "?";
}

std::string to_string(const NetworkProfile& network) {
  std::string s = to_string(network.kind);
  for (size_t i = 0; i < network.addresses.size(); ++i) s += (i ? "," : "=") + network.addresses[i];
  return s;
}

std::optional<Vendor> parse_vendor(std::string_view text) {
  if (text == "fastdds" || text == "fast") return Vendor::FastDDS;
  if (text == "cyclone" || text == "cyclonedds") return Vendor::Cyclone;
  if (text == "inprocess") return Vendor::InProcess;
  return std::nullopt;
}

namespace {
const char* const kNetworkForms =
    "loopback, any (multicast discovery), peers=ADDR[,ADDR...] (unicast discovery, no multicast) or "
    "discovery-server=ADDR:PORT[,ADDR:PORT...] (Fast DDS only)";
}

std::string resolve_ipv4(const std::string& host) {
  in_addr a{};
  if (::inet_pton(AF_INET, host.c_str(), &a) == 1) return host;
  addrinfo hints{};
  hints.ai_family = AF_INET;
  addrinfo* found = nullptr;
  const int rc = ::getaddrinfo(host.c_str(), nullptr, &hints, &found);
  if (rc != 0 || !found)
    throw BusError("network: cannot resolve host '" + host + "' to an IPv4 address (" + ::gai_strerror(rc) +
                   "); give its address instead");
  char text[INET_ADDRSTRLEN] = {};
  ::inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(found->ai_addr)->sin_addr, text, sizeof text);
  ::freeaddrinfo(found);
  return text;
}

std::pair<std::string, uint16_t> parse_server_address(const std::string& text) {
  const size_t colon = text.rfind(':');
  const std::string port_text = colon == std::string::npos ? "" : text.substr(colon + 1);
  char* end = nullptr;
  const long port = port_text.empty() ? 0 : std::strtol(port_text.c_str(), &end, 10);
  if (colon == 0 || port_text.empty() || *end != '\0' || port < 1 || port > 65535)
    throw BusError("network: discovery server '" + text + "' is not ADDR:PORT (e.g. 10.0.0.1:11811, the address "
                   "and port given to `fastdds discovery -l ADDR -p PORT`)");
  return {resolve_ipv4(text.substr(0, colon)), uint16_t(port)};
}

NetworkProfile parse_network(std::string_view text) {
  if (text == "loopback" || text == "lo") return Network::Loopback;
  if (text == "any" || text == "multicast") return Network::Any;
  const size_t eq = text.find('=');
  const std::string_view kind = text.substr(0, eq);
  NetworkProfile p;
  if (kind == "peers") {
    p.kind = Network::Peers;
  } else if (kind == "discovery-server") {
    p.kind = Network::DiscoveryServer;
  } else {
    throw BusError("network '" + std::string(text) + "' is none of " + kNetworkForms);
  }
  if (eq == std::string_view::npos || eq + 1 == text.size())
    throw BusError("network '" + std::string(text) + "': " + std::string(kind) + " needs its list, e.g. " +
                   (p.kind == Network::Peers ? "peers=10.0.0.1,10.0.0.2" : "discovery-server=10.0.0.1:11811"));
  std::istringstream items{std::string(text.substr(eq + 1))};
  for (std::string item; std::getline(items, item, ',');) {
    if (item.empty()) throw BusError("network '" + std::string(text) + "': an empty entry in the list");
    if (p.kind == Network::DiscoveryServer) parse_server_address(item);  // checked now, not at start-up
    p.addresses.push_back(item);
  }
  return p;
}

BusConfig BusConfig::from_environment() {
  BusConfig config;
  if (const char* v = std::getenv("HIPODE_DDS"); v && *v) {
    auto vendor = parse_vendor(v);
    if (!vendor || *vendor == Vendor::InProcess)
      throw BusError(std::string("HIPODE_DDS='") + v + "' is not fastdds or cyclone");
    config.vendor = *vendor;
  }
  if (const char* v = std::getenv("HIPODE_DDS_DOMAIN"); v && *v) {
    char* end = nullptr;
    const long id = std::strtol(v, &end, 10);
    if (*end != '\0' || id < 0 || id > 232) throw BusError(std::string("HIPODE_DDS_DOMAIN='") + v + "' is not 0..232");
    config.domain_id = static_cast<uint32_t>(id);
  }
  if (const char* v = std::getenv("HIPODE_DDS_NETWORK"); v && *v) {
    try {
      config.network = parse_network(v);
    } catch (const BusError& e) {
      throw BusError(std::string("HIPODE_DDS_NETWORK: ") + e.what());
    }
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

PortSpan domain_ports(uint32_t domain) {
  const int base = 7400 + 250 * int(domain);
  return {base, base + 11 + 2 * 31};  // d3 = 11 plus PG = 2 per participant index, up to index 31
}

std::optional<PortSpan> ephemeral_ports() {
  std::ifstream in("/proc/sys/net/ipv4/ip_local_port_range");
  PortSpan span;
  if (!(in >> span.first >> span.last)) return std::nullopt;
  return span;
}

bool overlaps(PortSpan a, PortSpan b) { return a.first <= b.last && b.first <= a.last; }

namespace {
// Said once per process and domain: the pipeline works, but another domain's process may hear it.
void warn_if_ephemeral(uint32_t domain) {
  static std::mutex mutex;
  static std::set<uint32_t> warned;
  const std::optional<PortSpan> ephemeral = ephemeral_ports();
  const PortSpan ports = domain_ports(domain);
  if (!ephemeral || !overlaps(ports, *ephemeral)) return;
  std::lock_guard lock(mutex);
  if (!warned.insert(domain).second) return;
  spdlog::warn("DDS domain {} uses UDP ports {}-{}, inside this host's ephemeral ports {}-{} "
               "(net.ipv4.ip_local_port_range): a socket the kernel gives another process there hears this domain, "
               "and DDS does not check domain ids (docs/bus.md, \"Domains and ephemeral ports\"); use a domain below "
               "102 or above 214, or move the ephemeral range (e.g. sysctl net.ipv4.ip_local_port_range=\"1024 7399\")",
               domain, ports.first, ports.last, ephemeral->first, ephemeral->last);
}
}  // namespace

std::unique_ptr<Participant> make_participant(const BusConfig& config) {
  if (config.vendor != Vendor::InProcess) warn_if_ephemeral(config.domain_id);
  switch (config.vendor) {
    case Vendor::FastDDS: return make_fastdds_participant(config);
    case Vendor::Cyclone: return make_cyclone_participant(config);
    case Vendor::InProcess: return make_inprocess_participant(config);
  }
  throw BusError("unknown vendor");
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
