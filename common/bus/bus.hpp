// One publish/subscribe API over two DDS vendors.
//
//   auto participant = hipode::bus::make_participant(config);   // Fast DDS or Cyclone DDS
//   auto writer = participant->writer<msg::Heartbeat>("hipode/x/heartbeat", "heartbeat");
//   writer.write(beat);
//
// Both backends are linked into every executable; BusConfig::vendor picks one
// at run time (a third, in-process, joins stages of one process). QoS comes from
// named profiles in data files (deploy/qos/), one file per vendor, kept
// equivalent (Qos.* in tests/bus/bus_test.cpp checks it).
// Writers and readers are thread-safe in both vendors; a Reader is meant to be
// drained by one thread.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "bus/message_fields.hpp"
#include "bus/messages.hpp"

namespace hipode::bus {

// InProcess: stages in one process only (bus/inprocess_backend.cpp; tests run stages as classes
// on it); no executable takes it (--dds is fastdds or cyclone).
enum class Vendor { FastDDS, Cyclone, InProcess };
enum class Network {
  Loopback,        // 127.0.0.1 only, unicast discovery: tests and single-host pipelines
  Any,             // every interface, multicast discovery: pipelines across machines
  Peers,           // every interface, no multicast: unicast discovery of the listed hosts (both vendors)
  DiscoveryServer  // Fast DDS only: a client of `fastdds discovery` servers, no multicast
};

// A network profile (--network, HIPODE_DDS_NETWORK): loopback, any, peers=ADDR[,ADDR...] or
// discovery-server=ADDR:PORT[,ADDR:PORT...] (the i-th server has id i, as ROS_DISCOVERY_SERVER).
struct NetworkProfile {
  Network kind = Network::Loopback;
  std::vector<std::string> addresses;  // peers: host names or IPv4 addresses; servers: ADDR:PORT
  NetworkProfile() = default;
  NetworkProfile(Network k) : kind(k) {}  // NOLINT: a bare kind is a profile without addresses
  bool operator==(Network k) const { return kind == k; }
};

const char* to_string(Vendor vendor);
const char* to_string(Network network);
std::string to_string(const NetworkProfile& network);  // the text parse_network reads back
std::optional<Vendor> parse_vendor(std::string_view text);
// Throws BusError saying what is wrong with `text` and what is accepted.
NetworkProfile parse_network(std::string_view text);
// An IPv4 address of `host` (an address or a name); throws BusError naming it.
std::string resolve_ipv4(const std::string& host);
// "ADDR:PORT" -> {IPv4 address, port}; throws BusError naming it.
std::pair<std::string, uint16_t> parse_server_address(const std::string& text);

// Errors of the bus itself (bad configuration, a vendor call that failed).
struct BusError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct BusConfig {
  Vendor vendor = Vendor::FastDDS;    // HIPODE_DDS (fastdds|cyclone)
  uint32_t domain_id = 0;             // HIPODE_DDS_DOMAIN
  NetworkProfile network;             // HIPODE_DDS_NETWORK (loopback|any|peers=...|discovery-server=...)
  std::string qos_dir;                // HIPODE_QOS_DIR, else the source tree's deploy/qos
  std::string participant_name = "hipode";
  // DDS Security (bus/security.hpp): a folder made by deploy/make-security.sh, empty for none
  // (HIPODE_SECURITY), and the identity in it (HIPODE_SECURITY_IDENTITY; empty: the participant
  // name with '/' as '.').
  std::string security_dir;
  std::string identity;

  // Defaults from the environment variables above.
  static BusConfig from_environment();
  std::string describe() const;
};

enum class MessageType {
#define HIPODE_ENUM_ENTRY(Name) Name,
  HIPODE_MESSAGE_TYPES(HIPODE_ENUM_ENTRY)
#undef HIPODE_ENUM_ENTRY
};

template <class T> struct MessageTypeOf;
#define HIPODE_TYPE_ENTRY(Name) \
  template <> struct MessageTypeOf<msg::Name> { static constexpr MessageType value = MessageType::Name; };
HIPODE_MESSAGE_TYPES(HIPODE_TYPE_ENTRY)
#undef HIPODE_TYPE_ENTRY

// Calls f(std::type_identity<msg::Name>{}) for the message type named by
// `type`: how a backend turns a MessageType back into a C++ type.
template <class F>
decltype(auto) visit_message_type(MessageType type, F&& f) {
  switch (type) {
#define HIPODE_VISIT_CASE(Name) \
  case MessageType::Name:       \
    return f(std::type_identity<msg::Name>{});
    HIPODE_MESSAGE_TYPES(HIPODE_VISIT_CASE)
#undef HIPODE_VISIT_CASE
  }
  throw std::logic_error("unknown MessageType");
}

// Type-erased endpoints; the typed Writer<T>/Reader<T> below are what stages use.
class RawWriter {
 public:
  virtual ~RawWriter() = default;
  // Blocks while the reliable history is full (flow control); throws BusError
  // if the vendor refuses the sample.
  virtual void write(const void* message) = 0;
  // Sends at once what a writer whose profile lets it hold samples (qos.hpp, `hold`) still holds;
  // it would go within that time anyway. For before a pause or another topic's word on the same data.
  virtual void flush() {}
  virtual uint32_t matched_readers() const = 0;
  // Waits until every matched reliable reader acknowledged what was written; false on timeout.
  // Used before a process exits after its last word (a sample still in flight when the
  // participant goes away is lost).
  virtual bool wait_for_acknowledgments(std::chrono::milliseconds timeout) = 0;
};

class RawReader {
 public:
  virtual ~RawReader() = default;
  // Appends up to `max` received samples to *(std::vector<T>*)out.
  virtual size_t take(void* out, size_t max) = 0;
  // Waits until data is available or the timeout passes.
  virtual bool wait(std::chrono::milliseconds timeout) = 0;
  virtual uint32_t matched_writers() const = 0;
};

template <class T>
class Writer {
 public:
  Writer() = default;
  explicit Writer(std::unique_ptr<RawWriter> raw) : raw_(std::move(raw)) {}
  void write(const T& message) { raw_->write(&message); }
  void flush() { raw_->flush(); }
  uint32_t matched_readers() const { return raw_->matched_readers(); }
  bool wait_for_acknowledgments(std::chrono::milliseconds timeout) { return raw_->wait_for_acknowledgments(timeout); }
  explicit operator bool() const { return raw_ != nullptr; }

 private:
  std::unique_ptr<RawWriter> raw_;
};

template <class T>
class Reader {
 public:
  Reader() = default;
  explicit Reader(std::unique_ptr<RawReader> raw) : raw_(std::move(raw)) {}
  size_t take(std::vector<T>& out, size_t max = SIZE_MAX) { return raw_->take(&out, max); }
  bool wait(std::chrono::milliseconds timeout) { return raw_->wait(timeout); }
  uint32_t matched_writers() const { return raw_->matched_writers(); }
  explicit operator bool() const { return raw_ != nullptr; }

 private:
  std::unique_ptr<RawReader> raw_;
};

class Participant {
 public:
  virtual ~Participant() = default;
  virtual Vendor vendor() const = 0;
  const BusConfig& config() const { return config_; }

  // `profile` names a QoS profile of deploy/qos (e.g. "stream_data").
  template <class T>
  Writer<T> writer(const std::string& topic, const std::string& profile) {
    return Writer<T>(make_writer(MessageTypeOf<T>::value, topic, profile));
  }
  template <class T>
  Reader<T> reader(const std::string& topic, const std::string& profile) {
    return Reader<T>(make_reader(MessageTypeOf<T>::value, topic, profile));
  }

 protected:
  explicit Participant(BusConfig config) : config_(std::move(config)) {}
  virtual std::unique_ptr<RawWriter> make_writer(MessageType type, const std::string& topic,
                                                 const std::string& profile) = 0;
  virtual std::unique_ptr<RawReader> make_reader(MessageType type, const std::string& topic,
                                                 const std::string& profile) = 0;
  BusConfig config_;
};

std::unique_ptr<Participant> make_participant(const BusConfig& config);

// Domains whose ports the kernel may hand out as ephemeral ones. RTPS gives domain d the UDP ports
// 7400 + 250 d + 0..73 (participant indices 0..31); neither vendor checks the domain id a
// participant announces, so a socket another process was given on one of those ports (Cyclone
// binds its transmit socket to an ephemeral port) hears domain d's discovery and matches it: a
// Cyclone reader on domain 139 took a whole stream from a Fast DDS writer on domain 213 (docs/bus.md).
struct PortSpan {
  int first = 0, last = 0;
};
PortSpan domain_ports(uint32_t domain);
// The kernel's ephemeral port range (net.ipv4.ip_local_port_range of this network namespace).
std::optional<PortSpan> ephemeral_ports();
bool overlaps(PortSpan a, PortSpan b);

// Backend factories (fastdds_backend.cpp, cyclone_backend.cpp, inprocess_backend.cpp).
std::unique_ptr<Participant> make_fastdds_participant(const BusConfig& config);
std::unique_ptr<Participant> make_cyclone_participant(const BusConfig& config);
std::unique_ptr<Participant> make_inprocess_participant(const BusConfig& config);
// Whether Fast DDS decodes these bytes as a `type` sample; false (never an exception) for bytes that
// are not one: such a sample is dropped, and its stream's accounting asks for it again (tests/bus).
bool fastdds_payload_decodes(MessageType type, const std::vector<uint8_t>& payload);

}  // namespace hipode::bus
