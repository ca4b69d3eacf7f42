// hipode-dashboard's stage as a class: a live view of a running pipeline (from the bus) or of
// finished runs (a folder), served over HTTP to a browser. The page (page/, built into the
// binary: no file or network needed at run time) draws the pipeline as a graph, every stream's
// accounting, the learners' scores on one chart and the augmenters' figures, updated by
// Server-Sent Events within push_every_s of a change. dashboard_main.cpp parses and runs this;
// hipode-launch --dashboard PORT starts it beside a pipeline.
//
// Paths: /  /dashboard.js  /dashboard.css  (the page), /api/state (the state as JSON), /events
// (SSE: an event "state" with the whole state, then one per change), /api/health (the server's
// counts). Anything else: 404.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bus/bus.hpp"
#include "dashboard/http_server.hpp"
#include "dashboard/pipeline_view.hpp"

namespace hipode::dashboard {

struct DashboardConfig {
  HttpServerOptions http;                                 // bind (127.0.0.1), port
  std::vector<std::string> streams{"real", "synthetic"};  // watched from the start; more as stages name them
  std::string run_dir;                                    // set: show this finished run, no bus
  std::string title;                                      // "": "hipode pipeline" or the folder's name
  double push_every_s = 0.25;                             // at most this often an update to the browsers
  double exit_after_s = 0;                                // > 0: serve this long, then exit 0
  ViewLimits limits;
};

class Dashboard {
 public:
  // participant: the bus to watch; nullptr with run_dir set.
  Dashboard(DashboardConfig config, bus::Participant* participant);
  ~Dashboard();

  // Loads the run (throws naming what is wrong) or subscribes, then listens (throws naming the
  // address if it cannot). url() is valid after.
  void start();
  std::string url() const;
  // Watches and serves until `stop` is set or exit_after_s passed; returns the exit code.
  int run(const std::atomic<bool>& stop);

  nlohmann::json state() const;  // what the page shows now
  HttpServerCounts counts() const;

 private:
  HttpResponse answer(const std::string& target) const;
  std::string state_text() const;
  double seconds() const;

  DashboardConfig config_;
  bus::Participant* participant_;
  mutable std::mutex mutex_;  // guards view_ and run_state_: the server thread reads them
  PipelineView view_;
  nlohmann::json run_state_;  // run_dir mode
  nlohmann::json header_;
  std::unique_ptr<class BusWatch> watch_;
  std::unique_ptr<HttpServer> server_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace hipode::dashboard
