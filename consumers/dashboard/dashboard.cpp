#include "dashboard/dashboard.hpp"

#include <sys/resource.h>

#include <thread>

#include "dashboard/bus_watch.hpp"
#include "dashboard/run_folder.hpp"

namespace hipode::dashboard {

namespace page {
// dashboard_page.cpp, generated at build time from page/ (embed_page.cmake).
extern const char kIndexHtml[];
extern const char kDashboardJs[];
extern const char kDashboardCss[];
}  // namespace page

namespace {

// Every open connection is a descriptor: let max_connections of them be open, as far as the
// hard limit allows.
void raise_descriptor_limit(size_t wanted) {
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0) return;
  const rlim_t target = std::min<rlim_t>(limit.rlim_max, rlim_t(wanted + 256));
  if (limit.rlim_cur < target) {
    limit.rlim_cur = target;
    setrlimit(RLIMIT_NOFILE, &limit);
  }
}

}  // namespace

Dashboard::Dashboard(DashboardConfig config, bus::Participant* participant)
    : config_(std::move(config)), participant_(participant), view_(config_.limits) {
  if (config_.run_dir.empty() && !participant_)
    throw std::invalid_argument("Dashboard: a live view needs a bus participant (or a run folder)");
}

Dashboard::~Dashboard() {
  if (server_) server_->stop();
}

double Dashboard::seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Dashboard::start() {
  if (!config_.run_dir.empty()) {
    run_state_ = load_run_folder(config_.run_dir);
    if (!config_.title.empty()) run_state_["title"] = config_.title;
  } else {
    header_ = {{"mode", "live"},
               {"title", config_.title.empty() ? std::string("hipode pipeline") : config_.title},
               {"bus", participant_->config().describe()}};
    for (const auto& s : config_.streams) view_.add_stream(s);
    watch_ = std::make_unique<BusWatch>(*participant_, view_);
  }
  raise_descriptor_limit(config_.http.max_connections);
  server_ = std::make_unique<HttpServer>(
      config_.http, [this](const std::string& target) { return answer(target); }, [this] { return state_text(); });
  server_->start();
}

std::string Dashboard::url() const {
  const std::string host = config_.http.bind == "0.0.0.0" ? "127.0.0.1" : config_.http.bind;
  return "http://" + host + ":" + std::to_string(server_ ? server_->port() : config_.http.port) + "/";
}

nlohmann::json Dashboard::state() const {
  std::lock_guard lock(mutex_);
  if (!config_.run_dir.empty()) return run_state_;
  return view_.snapshot(seconds(), header_);
}

std::string Dashboard::state_text() const {
  // Texts are UTF-8 already (the view cleans them); replace, never throw, all the same.
  return state().dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

HttpServerCounts Dashboard::counts() const { return server_ ? server_->counts() : HttpServerCounts{}; }

HttpResponse Dashboard::answer(const std::string& target) const {
  const std::string path = target.substr(0, target.find('?'));
  if (path == "/" || path == "/index.html") return {200, "text/html; charset=utf-8", page::kIndexHtml};
  if (path == "/dashboard.js") return {200, "text/javascript; charset=utf-8", page::kDashboardJs};
  if (path == "/dashboard.css") return {200, "text/css; charset=utf-8", page::kDashboardCss};
  if (path == "/api/state") return {200, "application/json", state_text()};
  if (path == "/api/health") {
    const HttpServerCounts c = counts();
    const nlohmann::json j{{"ok", true},          {"open", c.open},       {"subscribers", c.subscribers},
                           {"accepted", c.accepted}, {"refused", c.refused}, {"requests", c.requests},
                           {"client_errors", c.client_errors}};
    return {200, "application/json", j.dump()};
  }
  return {404, "text/plain; charset=utf-8", "404 Not Found: " + path.substr(0, 200) + " (paths: /, /api/state, /events)\n"};
}

int Dashboard::run(const std::atomic<bool>& stop) {
  using namespace std::chrono_literals;
  if (!server_) start();
  uint64_t pushed_version = 0;
  auto next_push = std::chrono::steady_clock::now();
  while (!stop) {
    if (config_.exit_after_s > 0 && seconds() > config_.exit_after_s) break;
    if (watch_) {
      std::lock_guard lock(mutex_);
      watch_->poll(seconds());
    }
    const auto now = std::chrono::steady_clock::now();
    if (watch_ && now >= next_push) {
      uint64_t version;
      {
        std::lock_guard lock(mutex_);
        version = view_.version();
      }
      if (version != pushed_version) {
        server_->broadcast("state", state_text());
        pushed_version = version;
        next_push = now + std::chrono::milliseconds(int64_t(config_.push_every_s * 1000));
      }
    }
    std::this_thread::sleep_for(watch_ ? 50ms : 200ms);
  }
  server_->stop();
  return 0;
}

}  // namespace hipode::dashboard
