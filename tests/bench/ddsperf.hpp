// ddsperf (Cyclone DDS's own throughput tool) as the bus ceiling the benchmarks print beside
// their figures: a pub and a sub process over the same Cyclone configuration hipode uses.
#pragma once

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "support/process.hpp"

namespace hipode::bench {

struct Rate {
  double samples_per_s = 0;
  double megabytes_per_s = 0;
};

// ddsperf pub/sub of `size`-byte samples over the same Cyclone configuration hipode uses; the
// median of the sub's per-second rates after the first second.
inline Rate ddsperf(size_t size, int domain, int seconds, const std::string& qos_dir, const std::string& logs) {
  setenv("CYCLONEDDS_URI", ("file://" + qos_dir + "/cyclone-loopback.xml").c_str(), 1);
  const std::string d = std::to_string(domain), dur = std::to_string(seconds + 1);
  testing::Process sub("/usr/bin/ddsperf", {"-i", d, "-D", dur, "-Qminmatch:1", "sub"}, logs, "ddsperf-sub-" + std::to_string(size));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  testing::Process pub("/usr/bin/ddsperf", {"-i", d, "-D", std::to_string(seconds), "pub", "size", std::to_string(size)}, logs,
              "ddsperf-pub-" + std::to_string(size));
  pub.wait(std::chrono::seconds(seconds + 10));
  sub.wait(std::chrono::seconds(seconds + 10));
  unsetenv("CYCLONEDDS_URI");
  // "... size 46000 total 129688 lost 0 delta 23794 lost 0 rate 23.79 kS/s 8756.40 Mb/s ..."
  static const std::regex line(R"(size (\d+) total \d+ lost \d+ delta \d+ lost \d+ rate ([0-9.]+) kS/s ([0-9.]+) Mb/s)");
  std::vector<double> rates;
  std::istringstream in(sub.stdout_text());
  for (std::string l; std::getline(in, l);) {
    std::smatch m;
    if (std::regex_search(l, m, line)) rates.push_back(std::stod(m[2]) * 1000);
  }
  if (rates.size() > 2) rates.erase(rates.begin());  // the first second includes start-up
  if (rates.empty()) {
    std::cerr << "ddsperf gave no rate for size " << size << "; see " << logs << "\n";
    return {};
  }
  std::sort(rates.begin(), rates.end());
  const double median = rates[rates.size() / 2];
  return {median, median * size / 1e6};
}

}  // namespace hipode::bench
