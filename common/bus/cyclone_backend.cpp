// Cyclone DDS 0.10 backend: hipode::msg types <-> idlc's generated C structs.
// Writing borrows the C++ buffers (no copy before serialization); reading
// copies out of samples the reader keeps (Cyclone refills their arrays).
#include <dds/dds.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <condition_variable>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>
#include <type_traits>
#include <vector>

#include <spdlog/spdlog.h>

#include "bus/bus.hpp"
#include "bus/qos.hpp"
#include "bus/security.hpp"
#include "cyclone/hipode.h"

#ifndef HIPODE_CYCLONE_SECURITY_DIR
#define HIPODE_CYCLONE_SECURITY_DIR ""
#endif

namespace hipode::bus {
namespace {

// ---- conversion: hipode::msg (neutral) -> C structs, borrowing -------------------

// Keeps the temporary arrays a borrowed C struct points into.
struct Scratch {
  std::vector<std::vector<hipode_SeqRange>> ranges;
  std::vector<std::vector<char*>> strings;
};

template <class D, class S>
void put(D& dst, const S& src, Scratch&) {
  if constexpr (std::is_enum_v<D> || std::is_enum_v<S>) {
    dst = static_cast<D>(src);
  } else {
    dst = src;
  }
}
void put(char*& dst, const std::string& src, Scratch&) { dst = const_cast<char*>(src.c_str()); }

template <class Seq, class T>
void borrow(Seq& dst, T* data, size_t size) {
  dst._buffer = data;
  dst._length = dst._maximum = static_cast<uint32_t>(size);
  dst._release = false;
}
template <class Seq, class T>
void put(Seq& dst, const std::vector<T>& src, Scratch&) {
  using Element = std::remove_pointer_t<decltype(dst._buffer)>;
  static_assert(sizeof(Element) == sizeof(T) && std::is_arithmetic_v<Element> == std::is_arithmetic_v<T>);
  borrow(dst, reinterpret_cast<Element*>(const_cast<T*>(src.data())), src.size());
}
void put(dds_sequence_string& dst, const std::vector<std::string>& src, Scratch& scratch) {
  auto& pointers = scratch.strings.emplace_back();
  for (const auto& s : src) pointers.push_back(const_cast<char*>(s.c_str()));
  borrow(dst, pointers.data(), pointers.size());
}
void put(dds_sequence_hipode_SeqRange& dst, const std::vector<msg::SeqRange>& src, Scratch& scratch) {
  auto& ranges = scratch.ranges.emplace_back();
  for (const auto& r : src) ranges.push_back(hipode_SeqRange{r.first, r.last});
  borrow(dst, ranges.data(), ranges.size());
}

// ---- conversion: C structs -> hipode::msg, copying ---------------------------------

template <class D, class S>
void get(D& dst, const S& src) {
  if constexpr (std::is_enum_v<D> || std::is_enum_v<S>) {
    dst = static_cast<D>(src);
  } else {
    dst = src;
  }
}
void get(std::string& dst, char* src) { dst = src ? src : ""; }  // exact match beats the template
template <class T, class Seq>
void get(std::vector<T>& dst, const Seq& src) {
  const auto* begin = reinterpret_cast<const T*>(src._buffer);
  dst.assign(begin, begin + src._length);
}
void get(std::vector<std::string>& dst, const dds_sequence_string& src) {
  dst.resize(src._length);
  for (uint32_t i = 0; i < src._length; ++i) get(dst[i], src._buffer[i]);
}
void get(std::vector<msg::SeqRange>& dst, const dds_sequence_hipode_SeqRange& src) {
  dst.resize(src._length);
  for (uint32_t i = 0; i < src._length; ++i) dst[i] = msg::SeqRange{src._buffer[i].first, src._buffer[i].last};
}

#define HIPODE_CPUT_FIELD(f) put(dst.f, src.f, scratch);
#define HIPODE_CGET_FIELD(f) get(dst.f, src.f);
#define HIPODE_CYCLONE_CONVERSIONS(Name)                                                  \
  void to_cyclone(hipode_##Name& dst, const msg::Name& src, Scratch& scratch) {          \
    HIPODE_FIELDS_##Name(HIPODE_CPUT_FIELD)                                               \
  }                                                                                       \
  void from_cyclone(msg::Name& dst, const hipode_##Name& src) { HIPODE_FIELDS_##Name(HIPODE_CGET_FIELD) }
HIPODE_MESSAGE_TYPES(HIPODE_CYCLONE_CONVERSIONS)

template <class Msg> struct CycloneTypes;
#define HIPODE_CYCLONE_TYPES(Name)                                                \
  template <> struct CycloneTypes<msg::Name> {                                    \
    using Data = hipode_##Name;                                                   \
    static const dds_topic_descriptor_t* descriptor() { return &hipode_##Name##_desc; } \
  };
HIPODE_MESSAGE_TYPES(HIPODE_CYCLONE_TYPES)

std::string cyclone_error(dds_return_t rc) { return std::string(dds_strretcode(rc)) + " (" + std::to_string(rc) + ")"; }

// ---- QoS from the profile file ---------------------------------------------------

struct QosDeleter {
  void operator()(dds_qos_t* q) const { dds_delete_qos(q); }
};
using QosPtr = std::unique_ptr<dds_qos_t, QosDeleter>;

QosPtr to_dds_qos(const QosPolicy& p) {
  QosPtr q(dds_create_qos());
  dds_qset_reliability(q.get(),
                       p.reliability == QosPolicy::Reliability::Reliable ? DDS_RELIABILITY_RELIABLE
                                                                         : DDS_RELIABILITY_BEST_EFFORT,
                       DDS_MSECS(p.max_blocking_time.count()));
  const bool keep_all = p.history == QosPolicy::History::KeepAll;
  dds_qset_history(q.get(), keep_all ? DDS_HISTORY_KEEP_ALL : DDS_HISTORY_KEEP_LAST, p.depth);
  dds_qset_resource_limits(q.get(), p.max_samples, p.max_instances, p.max_samples_per_instance);
  if (p.durability == QosPolicy::Durability::TransientLocal) {
    dds_qset_durability(q.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
    // Cyclone keeps durability_service.history for late joiners, not history.
    dds_qset_durability_service(q.get(), 0, DDS_HISTORY_KEEP_LAST, p.transient_depth(), p.max_samples,
                                p.max_instances, p.max_samples_per_instance);
  } else {
    dds_qset_durability(q.get(), DDS_DURABILITY_VOLATILE);
  }
  return q;
}

// ---- endpoints ---------------------------------------------------------------------

// Write batching is one switch for the whole process in Cyclone 0.10 (dds_write_set_batch): once on,
// a write leaves its sample in the writer's packet until the packet fills, the history is full or
// dds_write_flush; nothing sends a lone sample later. So every CycloneWriter flushes after each
// write, except a writer whose profile lets it hold samples: that one registers here, and this
// thread flushes it at most `hold` after the first sample it held.
class HeldWrites {
 public:
  struct Writer {
    dds_entity_t entity;
    std::chrono::nanoseconds hold;
    std::atomic<bool> holding{false};
  };

  static HeldWrites& instance() {
    static HeldWrites flusher;
    return flusher;
  }

  // After a write by `w`: the first sample held since the last flush starts its clock.
  void held(const std::shared_ptr<Writer>& w) {
    if (w->holding.exchange(true, std::memory_order_acq_rel)) return;
    std::lock_guard lock(mutex_);
    due_.push_back({std::chrono::steady_clock::now() + w->hold, w});
    wake_.notify_one();
  }

 private:
  struct Due {
    std::chrono::steady_clock::time_point at;
    std::shared_ptr<Writer> writer;
  };

  HeldWrites() : thread_([this] { run(); }) {}
  ~HeldWrites() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    wake_.notify_one();
    thread_.join();
  }

  void run() {
    std::unique_lock lock(mutex_);
    std::vector<std::shared_ptr<Writer>> now_due;
    while (!stop_) {
      if (due_.empty()) {
        wake_.wait(lock);
        continue;
      }
      // A copy: while this waits, held() may grow due_ and move its elements.
      const auto first_due =
          std::min_element(due_.begin(), due_.end(), [](const Due& a, const Due& b) { return a.at < b.at; })->at;
      if (wake_.wait_until(lock, first_due) != std::cv_status::timeout && !stop_) continue;
      const auto now = std::chrono::steady_clock::now();
      for (auto it = due_.begin(); it != due_.end();) {
        if (it->at <= now) {
          now_due.push_back(std::move(it->writer));
          it = due_.erase(it);
        } else {
          ++it;
        }
      }
      lock.unlock();
      for (const auto& w : now_due) {
        // Cleared first: a write racing with this flush registers again (one flush too many at worst).
        w->holding.store(false, std::memory_order_release);
        dds_write_flush(w->entity);  // a deleted writer's handle is refused, harmlessly
      }
      now_due.clear();
      lock.lock();
    }
  }

  std::mutex mutex_;
  std::condition_variable wake_;
  std::vector<Due> due_;
  bool stop_ = false;
  std::thread thread_;
};

template <class Msg>
class CycloneWriter final : public RawWriter {
 public:
  CycloneWriter(dds_entity_t writer, std::string topic, std::chrono::milliseconds hold)
      : writer_(writer), topic_(std::move(topic)) {
    if (hold.count() > 0) held_ = std::make_shared<HeldWrites::Writer>(writer, hold);
  }
  ~CycloneWriter() override { dds_delete(writer_); }  // deleting sends what it held

  void flush() override {
    if (held_) held_->holding.store(false, std::memory_order_release);
    dds_write_flush(writer_);
  }

  void write(const void* message) override {
    typename CycloneTypes<Msg>::Data sample{};
    Scratch scratch;
    to_cyclone(sample, *static_cast<const Msg*>(message), scratch);
    // TIMEOUT: the reliable history stayed full for max_blocking_time
    // (a slow reader); that is flow control, so wait again.
    for (int blocked = 1;; ++blocked) {
      const dds_return_t rc = dds_write(writer_, &sample);
      if (rc == DDS_RETCODE_OK) {
        if (held_) HeldWrites::instance().held(held_);
        else dds_write_flush(writer_);
        return;
      }
      if (rc == DDS_RETCODE_TIMEOUT && blocked % 10 == 0)
        spdlog::warn("Cyclone DDS: writes on '{}' blocked for {} max_blocking_time periods: a matched reader is not "
                     "taking data (or died and its lease has not expired yet)",
                     topic_, blocked);
      if (rc != DDS_RETCODE_TIMEOUT) throw BusError("Cyclone DDS: write on topic '" + topic_ + "' failed: " + cyclone_error(rc));
    }
  }

  bool wait_for_acknowledgments(std::chrono::milliseconds timeout) override {
    return dds_wait_for_acks(writer_, DDS_MSECS(timeout.count())) == DDS_RETCODE_OK;
  }
  uint32_t matched_readers() const override {
    dds_publication_matched_status_t status{};
    dds_get_publication_matched_status(writer_, &status);
    return status.current_count;
  }

 private:
  dds_entity_t writer_;
  std::string topic_;
  std::shared_ptr<HeldWrites::Writer> held_;  // null: sent at once
};

template <class Msg>
class CycloneReader final : public RawReader {
 public:
  CycloneReader(dds_entity_t participant, dds_entity_t reader) : reader_(reader) {
    waitset_ = dds_create_waitset(participant);
    condition_ = dds_create_readcondition(reader_, DDS_ANY_STATE);
    dds_waitset_attach(waitset_, condition_, reader_);
  }
  ~CycloneReader() override {
    dds_delete(waitset_);
    dds_delete(condition_);
    dds_delete(reader_);
    for (auto& sample : samples_) dds_sample_free(&sample, CycloneTypes<Msg>::descriptor(), DDS_FREE_CONTENTS);
  }

  size_t take(void* out, size_t max) override {
    auto& messages = *static_cast<std::vector<Msg>*>(out);
    size_t taken = 0;
    while (taken < max) {
      // Into this reader's own samples, not loaned ones: Cyclone reuses their arrays and strings
      // from one take to the next instead of allocating and freeing each of them per sample.
      void* samples[kChunk];
      for (int i = 0; i < kChunk; ++i) samples[i] = &samples_[i];
      dds_sample_info_t infos[kChunk];
      const int want = static_cast<int>(std::min<size_t>(kChunk, max - taken));
      const dds_return_t n = dds_take(reader_, samples, infos, want, want);
      if (n < 0) throw BusError("Cyclone DDS: take failed: " + cyclone_error(n));
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        from_cyclone(messages.emplace_back(), samples_[i]);
        ++taken;
      }
      if (n < want) break;
    }
    return taken;
  }

  bool wait(std::chrono::milliseconds timeout) override {
    const dds_return_t n = dds_waitset_wait(waitset_, nullptr, 0, DDS_MSECS(timeout.count()));
    return n > 0;
  }

  uint32_t matched_writers() const override {
    dds_subscription_matched_status_t status{};
    dds_get_subscription_matched_status(reader_, &status);
    return status.current_count;
  }

 private:
  static constexpr int kChunk = 64;
  dds_entity_t reader_;
  dds_entity_t waitset_ = 0;
  dds_entity_t condition_ = 0;
  std::array<typename CycloneTypes<Msg>::Data, kChunk> samples_{};
};

// ---- participant ---------------------------------------------------------------------

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw BusError("cannot read " + path + " (set --qos-dir or HIPODE_QOS_DIR to hipode's deploy/qos)");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A Cyclone domain can be created once per process; later participants join it.
void ensure_domain(const BusConfig& config) {
  static std::mutex mutex;
  static std::set<uint32_t> created;
  std::lock_guard lock(mutex);
  if (created.count(config.domain_id)) return;
  const Network kind = config.network.kind;
  if (kind == Network::DiscoveryServer)
    throw BusError("Cyclone DDS cannot use a Fast DDS discovery server (--network " + to_string(config.network) +
                   "): Cyclone has no discovery-server client. Use --network peers=ADDR[,ADDR...] with the hosts' "
                   "addresses (unicast discovery without multicast, which Fast DDS speaks too), or run this stage "
                   "on Fast DDS (--dds fastdds)");
  const std::string path =
      config.qos_dir + (kind == Network::Loopback ? "/cyclone-loopback.xml"
                        : kind == Network::Any    ? "/cyclone-any.xml"
                                                  : "/cyclone-peers.xml");
  std::string xml = read_file(path);
  if (kind == Network::Peers) {
    // The file's ${peers} becomes one <Peer> per listed host.
    std::string peers;
    for (const std::string& host : config.network.addresses) peers += "<Peer address=\"" + resolve_ipv4(host) + "\"/>";
    const size_t at = xml.find("${peers}");
    if (at == std::string::npos) throw BusError(path + " has no ${peers} for the peer list of --network peers=...");
    xml.replace(at, 8, peers);
  }
  const dds_entity_t domain = dds_create_domain(config.domain_id, xml.c_str());
  if (domain < 0 && domain != DDS_RETCODE_PRECONDITION_NOT_MET)
    throw BusError("Cyclone DDS: cannot create domain " + std::to_string(config.domain_id) + " from " + path + ": " +
                   cyclone_error(domain));
  created.insert(config.domain_id);
}

const QosProfiles& cyclone_profiles(const BusConfig& config) {
  static std::mutex mutex;
  static std::map<std::string, QosProfiles> cache;
  std::lock_guard lock(mutex);
  const std::string path = config.qos_dir + "/cyclone-qos.yaml";
  auto it = cache.find(path);
  if (it == cache.end()) it = cache.emplace(path, load_qos_yaml(path)).first;
  return it->second;
}

// The builtin plugins (dds_security_auth, _ac, _crypto) on the files of config's identity, as
// participant properties: per participant, unlike the domain XML's <Security>, which a process
// can give once. Cyclone loads the plugins by path (found at build time, common/bus/CMakeLists.txt).
void add_security(const BusConfig& config, dds_qos_t* qos) {
  const SecurityFiles files = security_files(config);
  const std::string plugins = HIPODE_CYCLONE_SECURITY_DIR;
  if (plugins.empty())
    throw BusError("Cyclone DDS: built without its security plugins (libdds_security_auth.so was not found at "
                   "build time; apt-get install libddsc0debian and rebuild)");
  const auto plugin = [&](const char* kind, const std::string& library, const std::string& what) {
    dds_qset_prop(qos, (std::string("dds.sec.") + kind + ".library.path").c_str(), (plugins + "/" + library).c_str());
    dds_qset_prop(qos, (std::string("dds.sec.") + kind + ".library.init").c_str(), ("init_" + what).c_str());
    dds_qset_prop(qos, (std::string("dds.sec.") + kind + ".library.finalize").c_str(), ("finalize_" + what).c_str());
  };
  plugin("auth", "libdds_security_auth.so", "authentication");
  plugin("access", "libdds_security_ac.so", "access_control");
  plugin("crypto", "libdds_security_crypto.so", "crypto");
  dds_qset_prop(qos, "dds.sec.auth.identity_ca", file_uri(files.identity_ca).c_str());
  dds_qset_prop(qos, "dds.sec.auth.identity_certificate", file_uri(files.identity_certificate).c_str());
  dds_qset_prop(qos, "dds.sec.auth.private_key", file_uri(files.private_key).c_str());
  dds_qset_prop(qos, "dds.sec.access.permissions_ca", file_uri(files.permissions_ca).c_str());
  dds_qset_prop(qos, "dds.sec.access.governance", file_uri(files.governance).c_str());
  dds_qset_prop(qos, "dds.sec.access.permissions", file_uri(files.permissions).c_str());
}

class CycloneParticipant final : public Participant {
 public:
  explicit CycloneParticipant(const BusConfig& config) : Participant(config), profiles_(cyclone_profiles(config)) {
    ensure_domain(config);
    dds_write_set_batch(true);  // for the writers allowed to hold samples; the others flush (HeldWrites)
    QosPtr qos(dds_create_qos());
    dds_qset_entity_name(qos.get(), config.participant_name.c_str());
    if (!config.security_dir.empty()) add_security(config, qos.get());
    participant_ = dds_create_participant(config.domain_id, qos.get(), nullptr);
    if (participant_ < 0)
      throw BusError("Cyclone DDS: cannot create a participant on domain " + std::to_string(config.domain_id) +
                     (config.security_dir.empty() ? "" : " with security from " + config.security_dir) + ": " +
                     cyclone_error(participant_) +
                     (config.security_dir.empty() ? "" : " (Cyclone's log above says which check failed)"));
  }
  ~CycloneParticipant() override { dds_delete(participant_); }

  Vendor vendor() const override { return Vendor::Cyclone; }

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
  const QosProfile& profile(const std::string& name) const {
    auto it = profiles_.find(name);
    if (it == profiles_.end()) throw BusError("Cyclone DDS: QoS profile '" + name + "' not in cyclone-qos.yaml");
    return it->second;
  }

  // `action` (publish, subscribe) names what the topic is for when DDS Security refuses it.
  template <class Msg>
  dds_entity_t topic(const std::string& name, const char* action) {
    std::lock_guard lock(mutex_);
    auto it = topics_.find(name);
    if (it != topics_.end()) return it->second;
    const dds_entity_t created = dds_create_topic(participant_, CycloneTypes<Msg>::descriptor(), name.c_str(), nullptr, nullptr);
    if (created == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY) refused(action, name);
    if (created < 0) throw BusError("Cyclone DDS: cannot create topic '" + name + "': " + cyclone_error(created));
    topics_[name] = created;
    return created;
  }

  template <class Msg>
  std::unique_ptr<RawWriter> make_typed_writer(const std::string& topic_name, const std::string& profile_name) {
    QosPtr qos = to_dds_qos(profile(profile_name).writer);
    const dds_entity_t writer = dds_create_writer(participant_, topic<Msg>(topic_name, "publish"), qos.get(), nullptr);
    if (writer == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY) refused("publish", topic_name);
    if (writer < 0)
      throw BusError("Cyclone DDS: no writer for topic '" + topic_name + "' with profile '" + profile_name +
                     "': " + cyclone_error(writer));
    return std::make_unique<CycloneWriter<Msg>>(writer, topic_name, profile(profile_name).writer.hold);
  }

  template <class Msg>
  std::unique_ptr<RawReader> make_typed_reader(const std::string& topic_name, const std::string& profile_name) {
    QosPtr qos = to_dds_qos(profile(profile_name).reader);
    const dds_entity_t reader = dds_create_reader(participant_, topic<Msg>(topic_name, "subscribe"), qos.get(), nullptr);
    if (reader == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY) refused("subscribe", topic_name);
    if (reader < 0)
      throw BusError("Cyclone DDS: no reader for topic '" + topic_name + "' with profile '" + profile_name +
                     "': " + cyclone_error(reader));
    return std::make_unique<CycloneReader<Msg>>(participant_, reader);
  }

  [[noreturn]] void refused(const std::string& action, const std::string& topic_name) const {
    throw BusError("Cyclone DDS: identity '" + identity_of(config_) + "' may not " + action + " '" +
                   topic_name + "' (DDS Security: not allowed by its permissions.xml)");
  }

  const QosProfiles& profiles_;
  dds_entity_t participant_ = 0;
  std::mutex mutex_;
  std::map<std::string, dds_entity_t> topics_;
};

}  // namespace

std::unique_ptr<Participant> make_cyclone_participant(const BusConfig& config) {
  return std::make_unique<CycloneParticipant>(config);
}

}  // namespace hipode::bus
