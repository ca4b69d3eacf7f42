#include "bus/qos.hpp"

#include <yaml-cpp/yaml.h>

#include <sstream>

#include "bus/bus.hpp"

namespace hipode::bus {

int32_t QosPolicy::transient_depth() const {
  if (durability == Durability::Volatile) return 0;
  if (history == History::KeepLast) return depth;
  return max_samples_per_instance > 0 ? max_samples_per_instance : max_samples;
}

std::string QosPolicy::describe() const {
  std::ostringstream out;
  out << (reliability == Reliability::Reliable ? "reliable" : "best_effort") << " block "
      << max_blocking_time.count() << "ms, "
      << (durability == Durability::TransientLocal ? "transient_local" : "volatile") << ", "
      << (history == History::KeepAll ? "keep_all" : "keep_last " + std::to_string(depth))
      << ", limits " << max_samples << "/" << max_instances << "/" << max_samples_per_instance;
  if (hold.count()) out << ", hold " << hold.count() << "ms";
  return out.str();
}

namespace {

QosPolicy parse_policy(const YAML::Node& node, const std::string& where, bool writer) {
  auto fail = [&](const std::string& what) -> QosPolicy {
    throw BusError(where + ": " + what);
  };
  if (!node || !node.IsMap()) return fail("missing or not a map");
  QosPolicy p;
  for (const auto& entry : node) {
    const std::string key = entry.first.as<std::string>();
    const YAML::Node& value = entry.second;
    try {
      if (key == "reliability") {
        const auto v = value.as<std::string>();
        if (v == "reliable") p.reliability = QosPolicy::Reliability::Reliable;
        else if (v == "best_effort") p.reliability = QosPolicy::Reliability::BestEffort;
        else fail("reliability '" + v + "' is not reliable|best_effort");
      } else if (key == "max_blocking_time_ms") {
        p.max_blocking_time = std::chrono::milliseconds(value.as<int64_t>());
      } else if (key == "durability") {
        const auto v = value.as<std::string>();
        if (v == "volatile") p.durability = QosPolicy::Durability::Volatile;
        else if (v == "transient_local") p.durability = QosPolicy::Durability::TransientLocal;
        else fail("durability '" + v + "' is not volatile|transient_local");
      } else if (key == "history") {
        const auto v = value.as<std::string>();
        if (v == "keep_all") p.history = QosPolicy::History::KeepAll;
        else if (v == "keep_last") p.history = QosPolicy::History::KeepLast;
        else fail("history '" + v + "' is not keep_all|keep_last");
      } else if (key == "depth") {
        p.depth = value.as<int32_t>();
      } else if (key == "max_samples") {
        p.max_samples = value.as<int32_t>();
      } else if (key == "max_instances") {
        p.max_instances = value.as<int32_t>();
      } else if (key == "max_samples_per_instance") {
        p.max_samples_per_instance = value.as<int32_t>();
      } else if (key == "hold_ms" && writer) {
        p.hold = std::chrono::milliseconds(value.as<int64_t>());
        if (p.hold.count() < 0 || p.hold.count() > 1000) fail("hold_ms " + std::to_string(p.hold.count()) + " is not 0..1000");
      } else if (key == "hold_ms") {
        fail("hold_ms is a writer setting (how long a written sample may wait for the next ones)");
      } else {
        fail("unknown key '" + key + "'");
      }
    } catch (const YAML::Exception& e) {
      fail("key '" + key + "': " + e.what());
    }
  }
  return p;
}

}  // namespace

QosProfiles load_qos_yaml(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw BusError("cannot read QoS file " + path + ": " + e.what() +
                   " (set --qos-dir or HIPODE_QOS_DIR to the folder holding it)");
  }
  if (!root.IsMap()) throw BusError(path + ": not a YAML map with a 'profiles' map");
  const YAML::Node profiles = root["profiles"];
  if (!profiles || !profiles.IsMap()) throw BusError(path + ": no 'profiles' map");
  QosProfiles result;
  try {
    for (const auto& entry : profiles) {
      const auto name = entry.first.as<std::string>();
      const std::string where = path + ": profile '" + name + "'";
      if (!entry.second.IsMap()) throw BusError(where + " must be a map with 'writer' and 'reader'");
      result[name] = QosProfile{parse_policy(entry.second["writer"], where + " writer", true),
                                parse_policy(entry.second["reader"], where + " reader", false)};
    }
  } catch (const YAML::Exception& e) {
    throw BusError(path + ": " + e.what());  // a key or value of the wrong shape
  }
  for (const char* name : kProfileNames) {
    if (!result.count(name)) throw BusError(path + ": required profile '" + std::string(name) + "' is missing");
  }
  return result;
}

std::string compare(const QosPolicy& a, const QosPolicy& b) {
  std::ostringstream diff;  // `hold` is Cyclone's alone (qos.hpp)
  if (a.reliability != b.reliability) diff << " reliability;";
  if (a.reliability == QosPolicy::Reliability::Reliable && a.max_blocking_time != b.max_blocking_time)
    diff << " max_blocking_time " << a.max_blocking_time.count() << " vs " << b.max_blocking_time.count() << ";";
  if (a.durability != b.durability) diff << " durability;";
  if (a.history != b.history) diff << " history kind;";
  if (a.history == QosPolicy::History::KeepLast && a.depth != b.depth)
    diff << " depth " << a.depth << " vs " << b.depth << ";";
  if (a.max_samples != b.max_samples) diff << " max_samples " << a.max_samples << " vs " << b.max_samples << ";";
  if (a.max_instances != b.max_instances)
    diff << " max_instances " << a.max_instances << " vs " << b.max_instances << ";";
  if (a.max_samples_per_instance != b.max_samples_per_instance)
    diff << " max_samples_per_instance " << a.max_samples_per_instance << " vs " << b.max_samples_per_instance << ";";
  return diff.str();
}

}  // namespace hipode::bus
