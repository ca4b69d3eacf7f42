// QoS profiles as data: a vendor-neutral description of the policies hipode
// sets, read from deploy/qos/cyclone-qos.yaml for Cyclone DDS and from Fast
// DDS's own XML (deploy/qos/fastdds.xml) through its API, so the two files can
// be compared (tests/bus/bus_test.cpp, Qos.*) and kept equivalent.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>

namespace hipode::bus {

// The profiles every vendor file must define; each has a writer and a reader side.
inline constexpr const char* kProfileNames[] = {"stream_data", "stream_control", "stream_feedback",
                                                "heartbeat", "status"};

struct QosPolicy {
  enum class Reliability { BestEffort, Reliable };
  enum class Durability { Volatile, TransientLocal };
  enum class History { KeepLast, KeepAll };

  Reliability reliability = Reliability::Reliable;
  std::chrono::milliseconds max_blocking_time{100};  // how long write() may block on a full history
  Durability durability = Durability::Volatile;
  History history = History::KeepLast;
  int32_t depth = 1;                                 // KEEP_LAST only
  int32_t max_samples = -1;                          // -1: unlimited
  int32_t max_instances = -1;
  int32_t max_samples_per_instance = -1;
  // Cyclone only, writers only (`hold_ms` in cyclone-qos.yaml): how long a written sample may wait
  // to share one packet with the samples written after it (Cyclone's write batching, which ddsperf
  // uses). 0 sends each sample at once. Not a DDS policy (LATENCY_BUDGET is request-offered and
  // makes Cyclone send from a queue thread); Fast DDS has no batching, so compare() skips it.
  std::chrono::milliseconds hold{0};

  // Samples a transient-local writer keeps for late joiners, per instance
  // (-1: all that the history keeps). Fast DDS keeps its writer history;
  // Cyclone needs durability_service set explicitly (its default is KEEP_LAST 1).
  int32_t transient_depth() const;
  std::string describe() const;
};

struct QosProfile {
  QosPolicy writer;
  QosPolicy reader;
};

using QosProfiles = std::map<std::string, QosProfile>;

// Reads the Cyclone profile file; throws BusError naming the file, profile and key.
QosProfiles load_qos_yaml(const std::string& path);

// Differences between two policies, "" when equivalent.
std::string compare(const QosPolicy& a, const QosPolicy& b);

}  // namespace hipode::bus

namespace hipode::bus {
struct BusConfig;
// The profiles of deploy/qos/fastdds.xml as Fast DDS itself parses them.
QosProfiles load_fastdds_profiles(const BusConfig& config);
}  // namespace hipode::bus
