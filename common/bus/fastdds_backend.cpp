// Fast DDS 2.9 backend: hipode::msg types <-> fastddsgen's generated classes.
#include <fastdds/dds/core/policy/QosPolicies.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastcdr/exceptions/Exception.h>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastrtps/utils/IPLocator.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <deque>
#include <map>
#include <mutex>
#include <type_traits>

#include <spdlog/spdlog.h>

#include "bus/bus.hpp"
#include "bus/qos.hpp"
#include "bus/security.hpp"
#include "fastdds/hipodePubSubTypes.h"

namespace hipode::bus {
namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

// ---- conversion: hipode::msg (neutral) <-> ::hipode (Fast generated) ----------

template <class D, class S>
void put(D& dst, const S& src) {
  if constexpr (std::is_enum_v<D> || std::is_enum_v<S>) {
    dst = static_cast<D>(src);
  } else {
    dst = src;
  }
}
template <class D, class S>
void get(D& dst, S& src) {
  if constexpr (std::is_enum_v<D> || std::is_enum_v<S>) {
    dst = static_cast<D>(src);
  } else {
    dst = std::move(src);
  }
}
void put(::hipode::SeqRange& dst, const msg::SeqRange& src);
void get(msg::SeqRange& dst, ::hipode::SeqRange& src);
template <class D, class S>
void put(std::vector<D>& dst, const std::vector<S>& src) {
  if constexpr (std::is_same_v<D, S>) {
    dst = src;
  } else {
    dst.resize(src.size());
    for (size_t i = 0; i < src.size(); ++i) put(dst[i], src[i]);
  }
}
template <class D, class S>
void get(std::vector<D>& dst, std::vector<S>& src) {
  if constexpr (std::is_same_v<D, S>) {
    dst = std::move(src);
  } else {
    dst.resize(src.size());
    for (size_t i = 0; i < src.size(); ++i) get(dst[i], src[i]);
  }
}

#define HIPODE_PUT_FIELD(f) put(dst.f(), src.f);
#define HIPODE_GET_FIELD(f) get(dst.f, src.f());
#define HIPODE_FAST_CONVERSIONS(Name)                                                     \
  [[maybe_unused]] void to_fast(::hipode::Name& dst, const msg::Name& src) {              \
    HIPODE_FIELDS_##Name(HIPODE_PUT_FIELD)                                                \
  }                                                                                       \
  [[maybe_unused]] void from_fast(msg::Name& dst, ::hipode::Name& src) {                  \
    HIPODE_FIELDS_##Name(HIPODE_GET_FIELD)                                                \
  }
HIPODE_MESSAGE_TYPES(HIPODE_FAST_CONVERSIONS)
HIPODE_FAST_CONVERSIONS(SeqRange)
void put(::hipode::SeqRange& dst, const msg::SeqRange& src) { to_fast(dst, src); }
void get(msg::SeqRange& dst, ::hipode::SeqRange& src) { from_fast(dst, src); }

// fastddsgen 2.9's deserialize catches only NotEnoughMemoryException (eProsima/Fast-DDS-Gen#168,
// fixed in Fast DDS 2.11): a payload that is not CDR threw BadParamException out of take() and
// ended a learner, once, under 5% loss and 1% reordering (Hosts.PipelineOverLossyLinks,
// 2026-12-21). Here any Fast CDR error makes the sample undecodable: Fast DDS drops it, and the
// stream's accounting asks for the batch again as for any loss.
template <class Generated>
class GuardedPubSubType final : public Generated {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return Generated::deserialize(payload, data);
    } catch (const eprosima::fastcdr::exception::Exception& e) {
      static std::atomic<int> said{0};
      if (said.fetch_add(1) < 5)
        spdlog::warn("Fast DDS: a {} sample could not be decoded ({}); dropped (a stream batch is asked for again)",
                     this->getName(), e.what());
      return false;
    }
  }
};

template <class Msg> struct FastTypes;
#define HIPODE_FAST_TYPES(Name)                                    \
  template <> struct FastTypes<msg::Name> {                        \
    using Data = ::hipode::Name;                                   \
    using PubSub = GuardedPubSubType<::hipode::Name##PubSubType>;  \
  };
HIPODE_MESSAGE_TYPES(HIPODE_FAST_TYPES)

void check(ReturnCode_t rc, const std::string& what) {
  if (rc != ReturnCode_t::RETCODE_OK) throw BusError("Fast DDS: " + what + " failed (code " + std::to_string(rc()) + ")");
}

// ---- endpoints ----------------------------------------------------------------

void warn_blocked(const std::string& topic, int timeouts) {
  spdlog::warn("Fast DDS: writes on '{}' blocked for {} max_blocking_time periods: a matched reader is not "
               "taking data (or died and its lease has not expired yet)",
               topic, timeouts);
}

template <class Msg>
class FastWriter final : public RawWriter {
 public:
  FastWriter(fdds::Publisher* publisher, fdds::DataWriter* writer) : publisher_(publisher), writer_(writer) {}
  ~FastWriter() override { publisher_->delete_datawriter(writer_); }

  void write(const void* message) override {
    std::lock_guard lock(mutex_);
    to_fast(sample_, *static_cast<const Msg*>(message));
    // A full KEEP_ALL history blocks for max_blocking_time and then times out:
    // that is flow control from a slow reader, so wait again.
    for (int blocked = 1;; ++blocked) {
      const ReturnCode_t rc = writer_->write(&sample_, fdds::HANDLE_NIL);
      if (rc == ReturnCode_t::RETCODE_OK) return;
      if (rc == ReturnCode_t::RETCODE_TIMEOUT && blocked % 10 == 0) warn_blocked(writer_->get_topic()->get_name(), blocked);
      if (rc != ReturnCode_t::RETCODE_TIMEOUT) {
        throw BusError("Fast DDS: write on topic '" + writer_->get_topic()->get_name() + "' failed (code " +
                       std::to_string(rc()) + ")");
      }
    }
  }

  bool wait_for_acknowledgments(std::chrono::milliseconds timeout) override {
    const auto ms = timeout.count();
    const eprosima::fastrtps::Duration_t max_wait(static_cast<int32_t>(ms / 1000),
                                                  static_cast<uint32_t>((ms % 1000) * 1000000));
    return writer_->wait_for_acknowledgments(max_wait) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }
  uint32_t matched_readers() const override {
    fdds::PublicationMatchedStatus status;
    writer_->get_publication_matched_status(status);
    return static_cast<uint32_t>(status.current_count);
  }

 private:
  fdds::Publisher* publisher_;
  fdds::DataWriter* writer_;
  std::mutex mutex_;
  typename FastTypes<Msg>::Data sample_;
};

template <class Msg>
class FastReader final : public RawReader {
 public:
  FastReader(fdds::Subscriber* subscriber, fdds::DataReader* reader) : subscriber_(subscriber), reader_(reader) {}
  ~FastReader() override { subscriber_->delete_datareader(reader_); }

  size_t take(void* out, size_t max) override {
    auto& messages = *static_cast<std::vector<Msg>*>(out);
    size_t taken = 0;
    fdds::SampleInfo info;
    while (taken < max && reader_->take_next_sample(&sample_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      from_fast(messages.emplace_back(), sample_);
      ++taken;
    }
    return taken;
  }

  bool wait(std::chrono::milliseconds timeout) override {
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(timeout).count();
    return reader_->wait_for_unread_message(
        eprosima::fastrtps::Duration_t(static_cast<int32_t>(ns / 1000000000), static_cast<uint32_t>(ns % 1000000000)));
  }

  uint32_t matched_writers() const override {
    fdds::SubscriptionMatchedStatus status;
    reader_->get_subscription_matched_status(status);
    return static_cast<uint32_t>(status.current_count);
  }

 private:
  fdds::Subscriber* subscriber_;
  fdds::DataReader* reader_;
  typename FastTypes<Msg>::Data sample_;
};

// ---- participant ----------------------------------------------------------------

// Fast DDS's own log goes to stderr through spdlog (its default consumer writes to stdout, which
// `--json` keeps for JSON), and its last errors are kept: when a participant cannot be created
// (a bad security setup), the reason is only in the log.
class LogToSpdlog final : public fdds::LogConsumer {
 public:
  void Consume(const fdds::Log::Entry& entry) override {
    std::string message = entry.message;
    while (!message.empty() && std::isspace(static_cast<unsigned char>(message.back()))) message.pop_back();
    const std::string text = std::string(entry.context.category ? entry.context.category : "") + ": " + message;
    if (entry.kind == fdds::Log::Kind::Error) {
      spdlog::warn("Fast DDS {}", text);
      std::lock_guard lock(mutex());
      if (std::find(errors().begin(), errors().end(), text) != errors().end()) return;
      errors().push_back(text);
      if (errors().size() > 4) errors().pop_front();
    } else {
      spdlog::debug("Fast DDS {}", text);
    }
  }
  // The errors logged since the last call (after flushing Fast DDS's log thread), joined by "; ".
  static std::string take_errors() {
    fdds::Log::Flush();
    std::lock_guard lock(mutex());
    std::string joined;
    for (const auto& e : errors()) joined += (joined.empty() ? "" : "; ") + e;
    errors().clear();
    return joined;
  }

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  static std::deque<std::string>& errors() {
    static std::deque<std::string> e;
    return e;
  }
};

void route_log_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    fdds::Log::ClearConsumers();
    fdds::Log::RegisterConsumer(std::make_unique<LogToSpdlog>());
  });
}

// The builtin plugins (PKI-DH, Access-Permissions, AES-GCM-GMAC) on the files of config's identity.
void add_security(const BusConfig& config, fdds::DomainParticipantQos& qos) {
  const SecurityFiles files = security_files(config);
  auto& properties = qos.properties().properties();
  const auto add = [&](const std::string& name, const std::string& value) { properties.emplace_back(name, value); };
  add("dds.sec.auth.plugin", "builtin.PKI-DH");
  add("dds.sec.auth.builtin.PKI-DH.identity_ca", file_uri(files.identity_ca));
  add("dds.sec.auth.builtin.PKI-DH.identity_certificate", file_uri(files.identity_certificate));
  add("dds.sec.auth.builtin.PKI-DH.private_key", file_uri(files.private_key));
  add("dds.sec.access.plugin", "builtin.Access-Permissions");
  add("dds.sec.access.builtin.Access-Permissions.permissions_ca", file_uri(files.permissions_ca));
  add("dds.sec.access.builtin.Access-Permissions.governance", file_uri(files.governance));
  add("dds.sec.access.builtin.Access-Permissions.permissions", file_uri(files.permissions));
  add("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

std::string profiles_path(const BusConfig& config) { return config.qos_dir + "/fastdds.xml"; }

void load_profiles_once(const BusConfig& config) {
  static std::mutex mutex;
  static std::map<std::string, bool> loaded;
  std::lock_guard lock(mutex);
  const std::string path = profiles_path(config);
  if (loaded[path]) return;
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(path) != ReturnCode_t::RETCODE_OK) {
    throw BusError("Fast DDS could not load QoS profiles from " + path +
                   " (missing or invalid XML; set --qos-dir or HIPODE_QOS_DIR to hipode's deploy/qos)");
  }
  loaded[path] = true;
}

// The participant profile of config's network, with the peers or discovery servers it lists.
fdds::DomainParticipantQos participant_qos(const BusConfig& config) {
  namespace rtps = eprosima::fastrtps::rtps;
  const Network kind = config.network.kind;
  const std::string profile = kind == Network::Loopback ? "hipode_loopback"
                              : kind == Network::Any    ? "hipode_any"
                                                        : "hipode_peers";
  fdds::DomainParticipantQos qos;
  if (fdds::DomainParticipantFactory::get_instance()->get_participant_qos_from_profile(profile, qos) !=
      ReturnCode_t::RETCODE_OK)
    throw BusError("Fast DDS: participant profile '" + profile + "' not found in " + profiles_path(config));
  auto& builtin = qos.wire_protocol().builtin;
  if (kind == Network::Peers) {
    // Port 0: Fast DDS probes the well-known ports of the first maxInitialPeersRange participants.
    for (const std::string& host : config.network.addresses) {
      rtps::Locator_t peer;
      rtps::IPLocator::setIPv4(peer, resolve_ipv4(host));
      builtin.initialPeersList.push_back(peer);
    }
  } else if (kind == Network::DiscoveryServer) {
    builtin.discovery_config.discoveryProtocol = rtps::DiscoveryProtocol_t::CLIENT;
    int id = 0;
    for (const std::string& text : config.network.addresses) {
      const auto [address, port] = parse_server_address(text);
      rtps::RemoteServerAttributes server;
      // The i-th server is `fastdds discovery -i i`: its GUID prefix is the default of that id.
      if (!rtps::get_server_client_default_guidPrefix(id, server.guidPrefix))
        throw BusError("Fast DDS: no default GUID prefix for discovery server id " + std::to_string(id) +
                       " (at most 256 servers)");
      rtps::Locator_t locator;
      rtps::IPLocator::setIPv4(locator, address);
      locator.port = port;
      server.metatrafficUnicastLocatorList.push_back(locator);
      builtin.discovery_config.m_DiscoveryServers.push_back(server);
      ++id;
    }
  }
  return qos;
}

class FastParticipant final : public Participant {
 public:
  explicit FastParticipant(const BusConfig& config) : Participant(config) {
    route_log_once();
    load_profiles_once(config);
    auto* factory = fdds::DomainParticipantFactory::get_instance();
    fdds::DomainParticipantQos qos = participant_qos(config);
    qos.name(config.participant_name);
    if (!config.security_dir.empty()) add_security(config, qos);
    LogToSpdlog::take_errors();
    participant_ = factory->create_participant(config.domain_id, qos);
    if (!participant_) {
      const std::string why = LogToSpdlog::take_errors();
      throw BusError("Fast DDS: cannot create a participant on domain " + std::to_string(config.domain_id) +
                     " (network " + to_string(config.network) + ")" +
                     (config.security_dir.empty() ? "" : " with security from " + config.security_dir) +
                     (why.empty() ? "" : ": " + why));
    }
    publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    if (!publisher_ || !subscriber_) throw BusError("Fast DDS: cannot create publisher/subscriber");
  }

  ~FastParticipant() override {
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }

  Vendor vendor() const override { return Vendor::FastDDS; }

  // The writer/reader policies of every profile, as Fast DDS parsed them.
  QosProfiles profiles() {
    QosProfiles result;
    for (const char* name : kProfileNames) {
      fdds::DataWriterQos wq;
      fdds::DataReaderQos rq;
      check(publisher_->get_datawriter_qos_from_profile(std::string(name) + "_writer", wq),
            std::string("data_writer profile ") + name + "_writer");
      check(subscriber_->get_datareader_qos_from_profile(std::string(name) + "_reader", rq),
            std::string("data_reader profile ") + name + "_reader");
      result[name] = QosProfile{to_policy(wq.reliability(), wq.durability(), wq.history(), wq.resource_limits()),
                                to_policy(rq.reliability(), rq.durability(), rq.history(), rq.resource_limits())};
    }
    return result;
  }

 protected:
  std::unique_ptr<RawWriter> make_writer(MessageType type, const std::string& topic_name,
                                         const std::string& profile) override {
    return visit_message_type(type, [&]<class Msg>(std::type_identity<Msg>) -> std::unique_ptr<RawWriter> {
      return make_typed_writer<Msg>(topic_name, profile);
    });
  }
  std::unique_ptr<RawReader> make_reader(MessageType type, const std::string& topic_name,
                                         const std::string& profile) override {
    return visit_message_type(type, [&]<class Msg>(std::type_identity<Msg>) -> std::unique_ptr<RawReader> {
      return make_typed_reader<Msg>(topic_name, profile);
    });
  }

 private:
  static QosPolicy to_policy(const fdds::ReliabilityQosPolicy& rel, const fdds::DurabilityQosPolicy& dur,
                             const fdds::HistoryQosPolicy& hist, const fdds::ResourceLimitsQosPolicy& lim) {
    QosPolicy p;
    p.reliability = rel.kind == fdds::RELIABLE_RELIABILITY_QOS ? QosPolicy::Reliability::Reliable
                                                               : QosPolicy::Reliability::BestEffort;
    p.max_blocking_time = std::chrono::milliseconds(static_cast<int64_t>(rel.max_blocking_time.seconds) * 1000 +
                                                    rel.max_blocking_time.nanosec / 1000000);
    p.durability = dur.kind == fdds::TRANSIENT_LOCAL_DURABILITY_QOS ? QosPolicy::Durability::TransientLocal
                                                                    : QosPolicy::Durability::Volatile;
    p.history = hist.kind == fdds::KEEP_ALL_HISTORY_QOS ? QosPolicy::History::KeepAll : QosPolicy::History::KeepLast;
    p.depth = hist.depth;
    p.max_samples = lim.max_samples;
    p.max_instances = lim.max_instances;
    p.max_samples_per_instance = lim.max_samples_per_instance;
    return p;
  }

  template <class Msg>
  fdds::Topic* topic(const std::string& name) {
    using PubSub = typename FastTypes<Msg>::PubSub;
    std::lock_guard lock(mutex_);
    auto it = topics_.find(name);
    if (it != topics_.end()) return it->second;
    fdds::TypeSupport type(new PubSub());
    const std::string type_name = type.get_type_name();
    if (!participant_->find_type(type_name).get()) {
      check(type.register_type(participant_), "register_type " + type_name);
    }
    fdds::Topic* created = participant_->create_topic(name, type_name, fdds::TOPIC_QOS_DEFAULT);
    if (!created) throw BusError("Fast DDS: cannot create topic '" + name + "' of type " + type_name);
    topics_[name] = created;
    return created;
  }

  template <class Msg>
  std::unique_ptr<RawWriter> make_typed_writer(const std::string& topic_name, const std::string& profile) {
    fdds::DataWriter* writer = publisher_->create_datawriter_with_profile(topic<Msg>(topic_name), profile + "_writer");
    if (!writer) {
      if (!config_.security_dir.empty()) refused("publish", topic_name);
      throw BusError("Fast DDS: no writer for topic '" + topic_name + "' with profile '" + profile + "_writer' of " +
                     profiles_path(config_) + " (missing profile, or resource limits that do not fit)");
    }
    return std::make_unique<FastWriter<Msg>>(publisher_, writer);
  }

  template <class Msg>
  std::unique_ptr<RawReader> make_typed_reader(const std::string& topic_name, const std::string& profile) {
    fdds::DataReader* reader = subscriber_->create_datareader_with_profile(topic<Msg>(topic_name), profile + "_reader");
    if (!reader) {
      if (!config_.security_dir.empty()) refused("subscribe", topic_name);
      throw BusError("Fast DDS: no reader for topic '" + topic_name + "' with profile '" + profile + "_reader' of " +
                     profiles_path(config_));
    }
    return std::make_unique<FastReader<Msg>>(subscriber_, reader);
  }

  // A secured participant's endpoint that Fast DDS would not create: its log says why (most often
  // access control: the identity's permissions do not grant the topic).
  [[noreturn]] void refused(const std::string& action, const std::string& topic_name) {
    const std::string why = LogToSpdlog::take_errors();
    throw BusError("Fast DDS: identity '" + identity_of(config_) + "' may not " + action + " '" +
                   topic_name + "' (DDS Security refused the endpoint" + (why.empty() ? "" : ": " + why) +
                   "; the grants are in its permissions.xml)");
  }

  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  std::mutex mutex_;
  std::map<std::string, fdds::Topic*> topics_;
};

}  // namespace

std::unique_ptr<Participant> make_fastdds_participant(const BusConfig& config) {
  return std::make_unique<FastParticipant>(config);
}

QosProfiles load_fastdds_profiles(const BusConfig& config) {
  FastParticipant participant(config);
  return participant.profiles();
}

// Whether Fast DDS's type support decodes `payload` as a `type` sample (false, never an exception,
// for bytes that are not one): the guard above, for tests/bus.
bool fastdds_payload_decodes(MessageType type, const std::vector<uint8_t>& payload) {
  return visit_message_type(type, [&](auto tag) {
    using Msg = typename decltype(tag)::type;
    typename FastTypes<Msg>::PubSub pubsub;
    typename FastTypes<Msg>::Data data;
    eprosima::fastrtps::rtps::SerializedPayload_t serialized(static_cast<uint32_t>(payload.size()));
    std::copy(payload.begin(), payload.end(), serialized.data);
    serialized.length = static_cast<uint32_t>(payload.size());
    return pubsub.deserialize(&serialized, &data);
  });
}

}  // namespace hipode::bus
