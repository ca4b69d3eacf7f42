#include "pipeline_runner.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

#include "bus/bus.hpp"
#include "bus/status.hpp"
#include "learning_curves.hpp"
#include "live_table.hpp"
#include "runtime/child_process.hpp"

namespace hipode::launch {

using namespace std::chrono_literals;
using nlohmann::json;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// A program name: a path if it has a '/', else bin_dir/name if that exists, else from PATH.
std::string find_program(const std::string& name, const std::string& bin_dir) {
  if (name.find('/') != std::string::npos) return name;
  if (fs::exists(bin_dir + "/" + name)) return bin_dir + "/" + name;
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path ? path : "");
  for (std::string d; std::getline(dirs, d, ':');)
    if (!d.empty() && ::access((d + "/" + name).c_str(), X_OK) == 0) return d + "/" + name;
  return name;
}

// logs/<stage>.{out,err}: a stage "augment/shard0" logs to logs/augment/shard0.out.
std::string file_name(const std::string& stage) {
  std::string out = stage;
  for (char& c : out)
    if (c == ' ' || c == '\\') c = '_';
  return out;
}

// Runs a command that makes something the stages need (the dataset, security identities), logs in
// logs/<what>.{out,err}. 0 when it succeeded, else the launcher's exit code (after saying why):
// 1 failed, 3 timed out, 4 interrupted.
int run_make_step(std::vector<std::string> make, const std::string& what, const std::string& logs,
                  const std::string& bin_dir, double grace_s, const std::function<bool()>& timed_out,
                  const StopRequest& stop) {
  const std::string program = find_program(make[0], bin_dir);
  make.erase(make.begin());
  try {
    runtime::ChildProcess maker(program, make, logs + "/" + what + ".out", logs + "/" + what + ".err", what,
                                {.own_process_group = true, .environment = {}, .stop_with_parent = true});
    std::optional<int> code;
    while (!(code = maker.wait(100ms))) {
      if (stop.signal || timed_out()) {
        ::kill(-maker.pid(), SIGTERM);
        if (!maker.wait(std::chrono::milliseconds(int64_t(grace_s * 1000)))) ::kill(-maker.pid(), SIGKILL);
        maker.wait(5s);
        std::cerr << "hipode-launch: " << (stop.signal ? "interrupted" : "timed out") << " while making the " << what
                  << std::endl;
        return stop.signal ? 4 : 3;
      }
    }
    if (*code != 0) {
      std::cerr << "hipode-launch: making the " << what << " failed (" << runtime::describe_exit(*code) << "; log "
                << logs << "/" << what << ".err):\n"
                << maker.stderr_tail(15) << std::endl;
      return 1;
    }
  } catch (const std::exception& e) {
    std::cerr << "hipode-launch: cannot make the " << what << ": " << e.what() << std::endl;
    return 1;
  }
  return 0;
}

// NAME=ROLE of every participant of a secured pipeline (its bus stages and the launcher) that has
// no identity in the security folder yet.
// With hosts, only `host`'s stages: each host keeps its own identities.
std::vector<std::string> missing_identities(const Pipeline& p, const std::string& host) {
  std::vector<std::string> missing;
  if (p.security_dir.empty()) return missing;
  const auto check = [&](const std::string& name, const std::string& role) {
    const std::string entry = name + "=" + role;
    if (!fs::exists(p.security_dir + "/identities/" + name + "/cert.pem") &&
        std::find(missing.begin(), missing.end(), entry) == missing.end())
      missing.push_back(entry);
  };
  check(kLauncherIdentity, "launcher");
  for (const Stage& s : p.stages)
    if (s.bus && (p.hosts.empty() || s.host == host)) check(s.identity(), s.security_role());
  return missing;
}

enum class RunState { Waiting, Running, Exited, Skipped };

struct StageRun {
  const Stage* stage = nullptr;
  bool remote = false;  // runs on another host: its state comes from that host's launcher
  int32_t remote_pid = 0;
  bool failure_seen = false;  // a remote optional stage's failure, said once
  std::unique_ptr<runtime::ChildProcess> child;
  RunState state = RunState::Waiting;
  std::optional<int> code;
  bool ready = false;
  bool stopped_by_launcher = false;
  Clock::time_point started, ended;
  std::string note;  // why it was skipped, what it waits for
  int restarts = 0;  // times started again after a failure (RestartPolicy)
  Clock::time_point not_before;  // a restart waits for its backoff
  std::optional<msg::ComponentStatus> status;
  std::optional<msg::LearnerReport> report;
  json result;  // the JSON object of its last stdout line, or null

  double seconds() const {
    if (state == RunState::Waiting || state == RunState::Skipped) return 0;
    return std::chrono::duration<double>((state == RunState::Exited ? ended : Clock::now()) - started).count();
  }
  std::string process_state() const {
    if (remote) return "on " + stage->host + ": " + local_state();
    return local_state();
  }
  std::string local_state() const {
    switch (state) {
      case RunState::Waiting: return "waiting" + (note.empty() ? "" : " (" + note + ")");
      case RunState::Skipped: return "not started";
      case RunState::Running: return ready ? "running, ready" : "running";
      case RunState::Exited:
        if (*code == 0) return "exited 0";
        return (stopped_by_launcher ? "stopped, " : "failed, ") + runtime::describe_exit(*code);
    }
    return "?";
  }
};

// ---- hosts: launchers tell each other their stages' process states -------------------------------
// On kLaunchStates (reliable, volatile, KEEP_ALL: written on change only, and all again when a new
// host appears), "hipode-launch/<host>/<stage>" is a stage's process state, detail "<kind>|<text>":
// kind waiting, running, exited, stopped or skipped; items_in 1 once ready; items_out the exit code;
// and "hipode-launch/<host>" the launcher's last word (Done/Failed). On kLaunchLiveness (best
// effort) "hipode-launch/<host>" every second. Not the transient-local KEEP_LAST status profile: a
// Cyclone launcher's updates on it stopped reaching a Fast DDS one for good in 2 runs of ~12 at 5%
// loss (most likely a lost sample overwritten in the writer's history and never given up).

constexpr const char* kLauncherPrefix = "hipode-launch/";
constexpr const char* kLaunchStates = "hipode/launch/states";
constexpr const char* kLaunchLiveness = "hipode/launch/liveness";

msg::ComponentStatus proxy_status(const StageRun& r) {
  msg::ComponentStatus s;
  s.component_name = kLauncherPrefix + r.stage->host + "/" + r.stage->name;
  s.role = "launcher";
  s.vendor = r.stage->vendor;
  s.pid = r.child ? r.child->pid() : 0;
  std::string kind;
  switch (r.state) {
    case RunState::Waiting: kind = "waiting", s.state = msg::ComponentState::Starting; break;
    case RunState::Running: kind = "running", s.state = msg::ComponentState::Running; break;
    case RunState::Skipped: kind = "skipped", s.state = msg::ComponentState::Failed; break;
    case RunState::Exited:
      kind = *r.code == 0 ? "exited" : r.stopped_by_launcher ? "stopped" : "exited";
      s.state = *r.code == 0 ? msg::ComponentState::Done : msg::ComponentState::Failed;
      s.items_out = uint64_t(*r.code);
      break;
  }
  s.items_in = r.ready ? 1 : 0;
  s.detail = kind + "|" + (r.state == RunState::Skipped ? r.note : r.local_state());
  return s;
}

// Applies another host's report of one of its stages; false if it is not one.
void apply_proxy(StageRun& r, const msg::ComponentStatus& s) {
  const size_t bar = s.detail.find('|');
  const std::string kind = s.detail.substr(0, bar), text = bar == std::string::npos ? "" : s.detail.substr(bar + 1);
  r.remote_pid = s.pid;
  if (s.items_in) r.ready = true;
  if (kind == "waiting") {
    r.state = RunState::Waiting;
    r.note = text;
  } else if (kind == "running") {
    if (r.state != RunState::Running) r.started = Clock::now();
    r.state = RunState::Running;
  } else if (kind == "exited" || kind == "stopped") {
    if (r.state != RunState::Exited) r.ended = Clock::now();
    if (r.state == RunState::Waiting) r.started = r.ended;
    r.state = RunState::Exited;
    r.code = int(s.items_out);
    r.stopped_by_launcher = kind == "stopped";
  } else if (kind == "skipped") {
    r.state = RunState::Skipped;
    r.note = text;
  }
}

// What this launcher knows of another host's launcher.
struct HostSeen {
  bool seen = false;
  bool final = false;            // it published Done/Failed: it has ended
  Clock::time_point last;        // when its last status arrived
  std::string detail;
};

// ---- tables -------------------------------------------------------------------------------

struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;

  std::string text() const {
    std::vector<size_t> width(header.size());
    for (size_t c = 0; c < header.size(); ++c) width[c] = header[c].size();
    for (const auto& r : rows)
      for (size_t c = 0; c < r.size() && c < width.size(); ++c) width[c] = std::max(width[c], r[c].size());
    std::ostringstream s;
    const auto line = [&](const std::vector<std::string>& r) {
      for (size_t c = 0; c < header.size(); ++c) {
        const std::string& v = c < r.size() ? r[c] : "";
        s << v;
        if (c + 1 < header.size()) s << std::string(width[c] - std::min(width[c], v.size()) + 2, ' ');
      }
      s << "\n";
    };
    line(header);
    std::vector<std::string> rule;
    for (size_t w : width) rule.push_back(std::string(w, '-'));
    line(rule);
    for (const auto& r : rows) line(r);
    return s.str();
  }
  std::string markdown() const {
    std::ostringstream s;
    const auto line = [&](const std::vector<std::string>& r) {
      s << "|";
      for (size_t c = 0; c < header.size(); ++c) {
        std::string v = c < r.size() ? r[c] : "";
        for (size_t p = 0; (p = v.find('|', p)) != std::string::npos; p += 2) v.replace(p, 1, "\\|");
        s << " " << v << " |";
      }
      s << "\n";
    };
    line(header);
    s << "|";
    for (size_t c = 0; c < header.size(); ++c) s << "---|";
    s << "\n";
    for (const auto& r : rows) line(r);
    return s.str();
  }
};

std::string shorten(std::string text, size_t max) {
  for (char& c : text)
    if (c == '\n' || c == '\t') c = ' ';
  if (text.size() > max) text = text.substr(0, max - 3) + "...";
  return text;
}

std::string fmt_number(double v) {
  if (!std::isfinite(v)) return std::to_string(v);
  if (v == std::floor(v) && std::fabs(v) < 1e15) return std::to_string(int64_t(v));
  std::ostringstream s;
  s << std::setprecision(6) << v;
  return s.str();
}

// The value of `key` in a stage's JSON as text; "-" if absent.
std::string cell(const json& j, const std::string& key) {
  if (!j.is_object() || !j.contains(key)) return "-";
  const json& v = j.at(key);
  if (v.is_number()) return fmt_number(v.get<double>());
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_null()) return "-";
  return shorten(v.dump(), 40);
}

// The first of `keys` present.
std::string first_cell(const json& j, std::initializer_list<const char*> keys) {
  for (const char* k : keys)
    if (std::string c = cell(j, k); c != "-") return c;
  return "-";
}

bool is_learner(const StageRun& r) {
  return r.result.is_object() && (r.result.contains("algo") || r.result.contains("last_score") || r.result.contains("best_score"));
}

std::string score_text(double last, double best) { return fmt_number(std::round(last * 10) / 10) + " / " + fmt_number(std::round(best * 10) / 10); }

Table summary_table(const std::vector<StageRun>& runs) {
  Table t{{"stage", "role", "vendor", "result", "seconds", "sent", "received", "synthetic accepted/rejected",
           "score last/best", "notes"},
          {}};
  for (const StageRun& r : runs) {
    const json& j = r.result;
    const std::string role = r.stage->role;
    std::string sent = "-", received = "-", synthetic = "-", score = "-", notes;
    if (role == "producer") {
      sent = first_cell(j, {"transitions", "published"});
      if (cell(j, "writer") != "-") notes += "writer " + cell(j, "writer");
      if (cell(j, "complete_readers") != "-") notes += (notes.empty() ? "" : ", ") + std::string("complete readers ") + cell(j, "complete_readers");
    } else if (role == "augmenter") {
      received = first_cell(j, {"real_received"});
      sent = first_cell(j, {"synthetic_published"});
      if (cell(j, "accepted") != "-" || cell(j, "rejected") != "-") {
        synthetic = cell(j, "accepted") + " / " + cell(j, "rejected");
        if (cell(j, "acceptance_rate") != "-") synthetic += " (" + cell(j, "acceptance_rate") + ")";
      }
      if (cell(j, "candidates") != "-") notes += "candidates " + cell(j, "candidates");
      if (cell(j, "value_lift") != "-") notes += (notes.empty() ? "" : ", ") + std::string("value lift ") + cell(j, "value_lift");
    } else if (is_learner(r)) {
      received = cell(j, "real_received");
      if (cell(j, "synthetic_received") != "-") received += " + " + cell(j, "synthetic_received") + " synthetic";
      if (cell(j, "last_score") != "-" || cell(j, "best_score") != "-") score = cell(j, "last_score") + " / " + cell(j, "best_score");
      if (cell(j, "algo") != "-") notes += cell(j, "algo");
      if (cell(j, "steps") != "-") notes += (notes.empty() ? "" : ", ") + cell(j, "steps") + " steps";
      if (cell(j, "last_return_mean") != "-")
        notes += (notes.empty() ? "" : ", ") + std::string("return ") + cell(j, "last_return_mean") + " +- " + cell(j, "last_return_std");
    } else {
      received = first_cell(j, {"rows", "transitions_received", "transitions", "real_received"});
      if (role == "tool" && received == "-") sent = first_cell(j, {"transitions", "published"});
      if (cell(j, "ok") != "-") notes += "ok " + cell(j, "ok");
    }
    if (score == "-" && r.report) score = score_text(r.report->normalized_score, r.report->best_normalized_score);
    if (r.remote) notes += (notes.empty() ? "" : ", ") + std::string("results on host ") + r.stage->host;
    else if (!j.is_object()) notes += (notes.empty() ? "" : ", ") + std::string("no JSON result");
    const std::string result = r.state == RunState::Exited ? (*r.code == 0 ? "ok" : r.process_state())
                               : r.state == RunState::Skipped ? "not started" + (r.note.empty() ? "" : " (" + r.note + ")")
                                                              : r.process_state();
    t.rows.push_back({r.stage->name + (r.remote ? " @" + r.stage->host : ""), role, r.stage->vendor, result, fmt_number(std::round(r.seconds() * 10) / 10), sent,
                      received, synthetic, score, notes.empty() ? "-" : notes});
  }
  return t;
}

// How far a stage is, as a bar: full once it exited 0 (or said Done), else the fraction its status
// names ("step 1200/5000", "training 32/200": a learner's steps, an augmenter's phase); "" when
// nothing says.
std::string stage_bar(const StageRun& r) {
  if (r.state == RunState::Exited && *r.code == 0) return progress_bar(1, 1);
  if (r.state != RunState::Running || !r.status) return "";
  if (r.status->state == msg::ComponentState::Done) return progress_bar(1, 1);
  if (r.status->state == msg::ComponentState::Failed) return "";
  const std::optional<Fraction> f = fraction_in(r.status->detail);
  return f ? progress_bar(f->done, f->total) : "";
}

// with_bars: a "progress" column of stage_bar (the table redrawn in place; the appended one keeps
// the columns that logs and tests read).
Table progress_table(const std::vector<StageRun>& runs, const std::map<std::string, msg::ComponentStatus>& others,
                     const std::map<std::string, HostSeen>& hosts, bool with_bars) {
  Table t{{"stage", "vendor", "pid", "process", "seconds", "bus state", "in", "out", "score last/best", "detail"}, {}};
  for (const StageRun& r : runs) {
    const std::string pid = r.child ? std::to_string(r.child->pid()) : r.remote_pid ? std::to_string(r.remote_pid) : "-";
    std::string bus = "-", in = "-", out = "-", detail = "-", score = "-";
    if (r.status) {
      bus = msg::to_string(r.status->state);
      in = std::to_string(r.status->items_in);
      out = std::to_string(r.status->items_out);
      detail = shorten(r.status->detail, 60);
    }
    if (r.report) score = score_text(r.report->normalized_score, r.report->best_normalized_score);
    const std::string secs = r.child || r.remote ? fmt_number(std::round(r.seconds())) : "-";
    t.rows.push_back({r.stage->name + (r.remote ? " @" + r.stage->host : ""), r.stage->vendor, pid, r.process_state(), secs,
                      bus, in, out, score, detail});
    if (with_bars) {
      const std::string bar = stage_bar(r);
      t.rows.back().insert(t.rows.back().begin() + 5, bar.empty() ? "-" : bar);
    }
  }
  // The other hosts' launchers: whether they are here, so a host not started yet is plain to see.
  for (const auto& [name, seen] : hosts) {
    const std::string state = !seen.seen  ? "not seen on the bus yet"
                              : seen.final ? "ended (" + seen.detail + ")"
                                           : "heard " + fmt_number(std::round(seconds_since(seen.last))) + " s ago";
    t.rows.push_back({"hipode-launch @" + name, "-", "-", state, "-", "-", "-", "-", "-", "-"});
  }
  for (const auto& [name, s] : others)
    t.rows.push_back({name + " (not launched)", s.vendor, std::to_string(s.pid), "-", "-", msg::to_string(s.state),
                      std::to_string(s.items_in), std::to_string(s.items_out), "-", shorten(s.detail, 60)});
  if (with_bars) {
    t.header.insert(t.header.begin() + 5, "progress");
    for (auto& row : t.rows)
      if (row.size() < t.header.size()) row.insert(row.begin() + 5, "-");
  }
  return t;
}

// ---- the run ---------------------------------------------------------------------------------

// SIGTERM to every running stage (its process group), SIGKILL to those left after `grace`.
void stop_all(std::vector<StageRun>& runs, double grace_s, const StopRequest& stop) {
  bool any = false;
  for (StageRun& r : runs)
    if (r.child && r.state == RunState::Running && r.child->running()) {
      r.stopped_by_launcher = true;
      ::kill(-r.child->pid(), SIGTERM);
      r.child->kill(SIGTERM);
      any = true;
    }
  if (!any) return;
  std::cerr << "hipode-launch: stopping the running stages (SIGTERM, SIGKILL after " << grace_s << " s)" << std::endl;
  const auto deadline = Clock::now() + std::chrono::milliseconds(int64_t(grace_s * 1000));
  bool escalated = false;
  for (;;) {
    bool left = false;
    for (StageRun& r : runs)
      if (r.child && r.state == RunState::Running && r.child->running()) left = true;
    if (!left) break;
    // A second signal to the launcher skips the grace period.
    if (!escalated && (Clock::now() > deadline || stop.count.load() >= 2)) {
      for (StageRun& r : runs)
        if (r.child && r.state == RunState::Running && r.child->running()) {
          std::cerr << "hipode-launch: " << r.stage->name << " did not stop; SIGKILL" << std::endl;
          ::kill(-r.child->pid(), SIGKILL);
          r.child->kill(SIGKILL);
        }
      escalated = true;
    }
    std::this_thread::sleep_for(20ms);
  }
  for (StageRun& r : runs)
    if (r.child && r.state == RunState::Running) {
      r.code = r.child->wait(5s);
      if (!r.code) r.code = 128 + SIGKILL;
      r.state = RunState::Exited;
      r.ended = Clock::now();
    }
}

json parse_result(const runtime::ChildProcess& child) {
  try {
    json j = json::parse(child.last_stdout_line());
    if (j.is_object()) return j;
  } catch (const std::exception&) {
  }
  return nullptr;
}

// The progress table redrawn in place on stderr, a terminal, with what else goes to std::cerr
// meanwhile printed above it.
struct InPlaceProgress {
  explicit InPlaceProgress(std::ostream& err) : terminal(err.rdbuf()), table(terminal), above(err, table) {}
  std::ostream terminal;  // stderr itself, past the redirection
  LiveTable table;
  AboveTable above;
};

// One run of a pipeline: what the launcher knows of every stage, its bus endpoints, and the phases
// of the run (prepare, join the bus, the loop of polls and starts, finish, summary).
class Run {
 public:
  Run(const Pipeline& p, const RunnerConfig& config, bool dataset_here, const StopRequest& stop)
      : p_(p), config_(config), host_(config.host), dataset_here_(dataset_here), stop_(stop),
        logs_(p.run_dir + "/logs"), self_name_(kLauncherPrefix + config.host) {}

  RunReport run() {
    if (const std::optional<RunReport> refused = prepare()) return *refused;
    if (!join_bus()) return {1, "failed", "cannot join the bus", "", nullptr};
    start_dashboard();
    make_stage_table();
    loop();
    finish();
    leave_progress_on_screen();
    RunReport report = summarize();
    stop_dashboard();
    return report;
  }

 private:
  bool is_local(const Stage& s) const { return p_.hosts.empty() || s.host == host_; }
  bool timed_out() const { return p_.timeout_s > 0 && seconds_since(start_) > p_.timeout_s; }
  static RunReport ended(int code, std::string message) {
    const char* result = code == 1 ? "failed" : code == 2 ? "refused" : code == 3 ? "timeout" : "interrupted";
    return {code, result, std::move(message), "", nullptr};
  }

  // The executables, the run folder, the dataset and security identities (made if missing), the
  // discovery server this host runs. A report if the run cannot go on (its reason said on stderr).
  std::optional<RunReport> prepare() {
    for (const Stage& s : p_.stages)
      if (is_local(s) && ::access(s.program(config_.bin_dir).c_str(), X_OK) != 0) {
        const std::string why = "stage '" + s.name + "': no executable " + s.program(config_.bin_dir) +
                                " (build it: cmake --build build --target " + s.exe + ")";
        std::cerr << "hipode-launch: " << why << std::endl;
        return ended(2, why);
      }
    std::error_code ec;
    fs::create_directories(logs_, ec);
    if (ec) {
      std::cerr << "hipode-launch: cannot make " << logs_ << ": " << ec.message() << std::endl;
      return ended(2, "cannot make " + logs_ + ": " + ec.message());
    }
    if (!config_.description.empty())
      fs::copy_file(config_.description, p_.run_dir + "/pipeline.yaml", fs::copy_options::overwrite_existing, ec);
    {
      std::ofstream resolved(p_.run_dir + "/pipeline.resolved.yaml");
      resolved << "# " << config_.description << " as hipode-launch ran it (overrides and substitutions applied)\n"
               << p_.resolved << "\n";
    }
    start_ = Clock::now();
    std::cerr << "hipode-launch: pipeline '" << p_.name << "', " << p_.stages.size() << " stages, domain " << p_.domain
              << (host_.empty() ? "" : ", host " + host_) << (p_.network.empty() ? "" : ", network " + p_.network)
              << ", run folder " << p_.run_dir << std::endl;
    const auto timed_out = [this] { return this->timed_out(); };

    // The dataset, made if missing.
    if (dataset_here_ && !p_.dataset.empty() && !fs::exists(p_.dataset)) {
      if (p_.dataset_make.empty()) {
        std::cerr << "hipode-launch: dataset " << p_.dataset
                  << " does not exist and the description has no dataset.make" << std::endl;
        return ended(1, "dataset " + p_.dataset + " does not exist");
      }
      std::cerr << "hipode-launch: making dataset " << p_.dataset << ": " << shell_join(p_.dataset_make) << std::endl;
      if (const int code = run_make_step(p_.dataset_make, "dataset", logs_, config_.bin_dir, p_.grace_s, timed_out, stop_);
          code != 0)
        return ended(code, "making the dataset");
      if (!fs::exists(p_.dataset)) {
        std::cerr << "hipode-launch: making the dataset exited 0 but did not make " << p_.dataset << " (log " << logs_
                  << "/dataset.err)" << std::endl;
        return ended(1, "making the dataset did not make " + p_.dataset);
      }
      std::cerr << "hipode-launch: dataset made in " << fmt_number(std::round(seconds_since(start_) * 10) / 10) << " s"
                << std::endl;
    }

    // DDS Security: the identities that are missing, made if the description says how.
    if (const std::vector<std::string> missing = missing_identities(p_, host_); !missing.empty()) {
      if (p_.security_make.empty()) {
        std::cerr << "hipode-launch: no DDS Security identity for " << shell_join(missing) << " in " << p_.security_dir
                  << " (make them: deploy/make-security.sh " << p_.security_dir << " " << shell_join(missing)
                  << ", or give the description's security a make command)" << std::endl;
        return ended(1, "no DDS Security identity for " + shell_join(missing));
      }
      std::vector<std::string> make = p_.security_make;
      make.push_back(p_.security_dir);
      make.insert(make.end(), missing.begin(), missing.end());
      std::cerr << "hipode-launch: making DDS Security identities: " << shell_join(make) << std::endl;
      if (const int code = run_make_step(make, "security", logs_, config_.bin_dir, p_.grace_s, timed_out, stop_);
          code != 0)
        return ended(code, "making the DDS Security identities");
      if (const std::vector<std::string> still = missing_identities(p_, host_); !still.empty()) {
        std::cerr << "hipode-launch: security.make exited 0 but made no identity for " << shell_join(still) << " (log "
                  << logs_ << "/security.err)" << std::endl;
        return ended(1, "security.make made no identity for " + shell_join(still));
      }
    }

    // The Fast DDS discovery server the description places on this host, before any participant.
    if (!host_.empty() && host_ == p_.discovery_host) {
      const std::vector<std::string> server = p_.discovery_command(bus::BusConfig::from_environment().qos_dir);
      std::vector<std::string> command = server;
      const std::string program = find_program(command[0], config_.bin_dir);
      command.erase(command.begin());
      try {
        discovery_ = std::make_unique<runtime::ChildProcess>(
            program, command, logs_ + "/discovery-server.out", logs_ + "/discovery-server.err", "discovery-server",
            runtime::ChildOptions{.own_process_group = true, .environment = {}, .stop_with_parent = true});
      } catch (const std::exception& e) {
        std::cerr << "hipode-launch: cannot start the discovery server (" << program
                  << ", Debian package fastdds-tools): " << e.what() << std::endl;
        return ended(1, std::string("cannot start the discovery server: ") + e.what());
      }
      if (const auto code = discovery_->wait(500ms)) {
        std::cerr << "hipode-launch: the discovery server `" << shell_join(server)
                  << "` exited at once (" << runtime::describe_exit(*code)
                  << "; is the address on this host, the port free?):\n"
                  << discovery_->stderr_tail(15) << discovery_->stdout_text() << std::endl;
        return ended(1, "the discovery server exited at once");
      }
      std::cerr << "hipode-launch: started the discovery server (pid " << discovery_->pid()
                << "): " << shell_join(server) << std::endl;
    }
    return std::nullopt;
  }

  // The status readers a stage of this pipeline can count on: this launcher, the other hosts'
  // launchers, and the dashboard this launcher started (a dashboard started by hand, or by another
  // host's launcher, is not counted: a stage shorter than discovery may end unseen by it).
  uint32_t status_readers() const {
    return (participant_ ? 1u : 0u) + uint32_t(hosts_seen_.size()) + (dashboard_ && dashboard_->running() ? 1u : 0u);
  }
  // The readers of learner reports it knows: the dashboard it started.
  uint32_t report_readers() const { return dashboard_ && dashboard_->running() ? 1u : 0u; }

  // hipode-dashboard on the pipeline's bus (config_.dashboard_port), its URL on stderr. A dashboard
  // that does not start is said and left out: the pipeline does not need it.
  void start_dashboard() {
    if (config_.dashboard_port < 0) return;
    std::vector<std::string> args{"--dds", p_.status_vendor, "--domain", std::to_string(p_.domain), "--port",
                                  std::to_string(config_.dashboard_port), "--title", p_.name};
    if (!p_.network.empty()) args.insert(args.end(), {"--network", p_.network});
    if (!p_.security_dir.empty()) args.insert(args.end(), {"--security", p_.security_dir, "--identity", kLauncherIdentity});
    const std::string program = config_.bin_dir + "/hipode-dashboard";
    try {
      dashboard_ = std::make_unique<runtime::ChildProcess>(
          program, args, logs_ + "/dashboard.out", logs_ + "/dashboard.err", "dashboard",
          runtime::ChildOptions{.own_process_group = true, .environment = {}, .stop_with_parent = true});
      if (const auto line = dashboard_->wait_for_line("ready ", 20s)) {
        dashboard_url_ = line->substr(6);
        std::cerr << "hipode-launch: dashboard: " << dashboard_url_ << " (hipode-dashboard, pid " << dashboard_->pid()
                  << ")" << std::endl;
        return;
      }
      std::cerr << "hipode-launch: the dashboard did not start (" << dashboard_->stderr_tail(3)
                << "); the pipeline runs without it (log " << logs_ << "/dashboard.err)" << std::endl;
    } catch (const std::exception& e) {
      std::cerr << "hipode-launch: cannot start the dashboard " << program << " (" << e.what()
                << "); the pipeline runs without it" << std::endl;
    }
    if (dashboard_ && dashboard_->running()) dashboard_->kill(SIGKILL);
    dashboard_.reset();
  }

  void stop_dashboard() {
    if (!dashboard_) return;
    if (config_.dashboard_linger_s > 0 && stop_.count.load() == 0 && dashboard_->running()) {
      std::cerr << "hipode-launch: the dashboard stays at " << dashboard_url_ << " for "
                << fmt_number(config_.dashboard_linger_s) << " s (Ctrl-C ends it)" << std::endl;
      const auto until = Clock::now() + std::chrono::milliseconds(int64_t(config_.dashboard_linger_s * 1000));
      while (Clock::now() < until && stop_.count.load() == 0 && dashboard_->running())
        std::this_thread::sleep_for(100ms);
    }
    dashboard_->kill(SIGTERM);
    if (!dashboard_->wait(std::chrono::milliseconds(int64_t(p_.grace_s * 1000)))) dashboard_->kill(SIGKILL);
    dashboard_->wait(5s);
  }

  // The launcher's own participant: status and learner reports of every stage; with hosts, this
  // host's stage states for the others and theirs. False if a launcher with a host cannot join.
  bool join_bus() {
    if (config_.no_bus) return true;
    try {
      bus::BusConfig config = bus::BusConfig::from_environment();
      config.vendor = *bus::parse_vendor(p_.status_vendor);
      config.domain_id = p_.domain;
      if (!p_.network.empty()) config.network = bus::parse_network(p_.network);
      config.participant_name = host_.empty() ? "hipode-launch" : "hipode-launch/" + host_;
      if (!p_.security_dir.empty()) {
        config.security_dir = p_.security_dir;
        config.identity = kLauncherIdentity;
      }
      participant_ = bus::make_participant(config);
      status_reader_ = participant_->reader<msg::ComponentStatus>(bus::kStatusTopic, "status");
      report_reader_ = participant_->reader<msg::LearnerReport>(bus::kLearnerReportTopic, "status");
      if (!host_.empty()) {
        proxy_writer_ = participant_->writer<msg::ComponentStatus>(kLaunchStates, "stream_feedback");
        proxy_reader_ = participant_->reader<msg::ComponentStatus>(kLaunchStates, "stream_feedback");
        liveness_writer_ = participant_->writer<msg::ComponentStatus>(kLaunchLiveness, "heartbeat");
        liveness_reader_ = participant_->reader<msg::ComponentStatus>(kLaunchLiveness, "heartbeat");
      }
    } catch (const std::exception& e) {
      if (!host_.empty()) {
        std::cerr << "hipode-launch: cannot join the bus, which a launcher with --host needs to follow the other "
                  << "hosts: " << e.what() << std::endl;
        return false;
      }
      std::cerr << "hipode-launch: not on the bus (" << e.what() << "); progress from process states only" << std::endl;
      participant_.reset();
    }
    return true;
  }

  void make_stage_table() {
    runs_.resize(p_.stages.size());
    for (size_t i = 0; i < p_.stages.size(); ++i) {
      runs_[i].stage = &p_.stages[i];
      runs_[i].remote = !is_local(p_.stages[i]);
      by_name_[p_.stages[i].name] = i;
    }
    // The other hosts' launchers (those with stages, and the discovery server's).
    for (const Stage& s : p_.stages)
      if (!is_local(s)) hosts_seen_[s.host];
    if (!p_.discovery_host.empty() && p_.discovery_host != host_) hosts_seen_[p_.discovery_host];
    next_self_ = Clock::now();
  }

  // With hosts: this host's stage states, each when it changed, and the launcher itself every second.
  void publish_proxies(bool final_word, msg::ComponentState self_state) {
    if (!proxy_writer_) return;
    try {
      for (const StageRun& r : runs_) {
        if (r.remote) continue;
        msg::ComponentStatus s = proxy_status(r);
        auto it = published_.find(s.component_name);
        if (it != published_.end() && it->second.state == s.state && it->second.detail == s.detail &&
            it->second.items_in == s.items_in && it->second.pid == s.pid)
          continue;
        s.time_ns = uint64_t(std::chrono::steady_clock::now().time_since_epoch().count());
        proxy_writer_.write(s);
        published_[s.component_name] = s;
      }
      if (final_word || Clock::now() >= next_self_) {
        msg::ComponentStatus self;
        self.component_name = self_name_;
        self.role = "launcher";
        self.vendor = p_.status_vendor;
        self.pid = int32_t(::getpid());
        self.state = self_state;
        self.detail = launcher_state_;
        self.time_ns = uint64_t(std::chrono::steady_clock::now().time_since_epoch().count());
        liveness_writer_.write(self);
        if (final_word) proxy_writer_.write(self);
        next_self_ = Clock::now() + 1s;
      }
    } catch (const std::exception& e) {
      std::cerr << "hipode-launch: cannot publish this host's stage states: " << e.what() << std::endl;
    }
  }

  // Statuses and reports from the bus, matched to the stages (by pid, else by name).
  void take_bus() {
    if (!participant_) return;
    statuses_.clear();
    if (proxy_reader_) proxy_reader_.take(statuses_);
    if (liveness_reader_) liveness_reader_.take(statuses_);
    status_reader_.take(statuses_);
    for (msg::ComponentStatus& s : statuses_) {
      if (s.role == "launcher" && s.component_name.rfind(kLauncherPrefix, 0) == 0) {
        take_launcher_status(s);
        continue;
      }
      std::optional<size_t> match;
      // A remote stage by name first: its pid means nothing here (and may be a local child's).
      if (by_name_.count(s.component_name) && runs_[by_name_[s.component_name]].remote)
        match = by_name_[s.component_name];
      for (size_t i = 0; !match && i < runs_.size(); ++i)
        if (runs_[i].child && runs_[i].child->pid() == s.pid) match = i;
      if (!match && by_name_.count(s.component_name)) match = by_name_[s.component_name];
      if (match) {
        component_stage_[s.component_name] = runs_[*match].stage->name;
        if (s.state == msg::ComponentState::Running || s.state == msg::ComponentState::Done) runs_[*match].ready = true;
        runs_[*match].status = std::move(s);
      } else {
        others_[s.component_name] = std::move(s);
      }
    }
    new_reports_.clear();
    report_reader_.take(new_reports_);
    for (msg::LearnerReport& r : new_reports_) reports_[r.learner] = std::move(r);
    for (auto& [learner, report] : reports_) {
      std::string stage = learner;
      if (component_stage_.count(learner)) stage = component_stage_[learner];
      if (by_name_.count(stage)) runs_[by_name_[stage]].report = report;
    }
  }

  // Another host's launcher: itself (hipode-launch/<host>) or one of its stages (.../<stage>).
  void take_launcher_status(const msg::ComponentStatus& s) {
    const std::string rest = s.component_name.substr(std::string(kLauncherPrefix).size());
    const size_t slash = rest.find('/');
    const std::string from = rest.substr(0, slash);
    if (from == host_ || !hosts_seen_.count(from)) {
      if (from == host_ && slash == std::string::npos && s.pid != int32_t(::getpid()) && !host_.empty())
        std::cerr << "hipode-launch: another launcher (pid " << s.pid << ") says it is host " << host_
                  << " too; only one may run per host" << std::endl;
      return;
    }
    HostSeen& seen = hosts_seen_[from];
    if (!seen.seen) published_.clear();  // a new host: it has missed what was written before
    seen.seen = true;
    seen.last = Clock::now();
    if (slash == std::string::npos) {
      // The last word comes reliably; a liveness sample that overtook it does not undo it.
      seen.final |= s.state == msg::ComponentState::Done || s.state == msg::ComponentState::Failed;
      if (seen.final && s.state != msg::ComponentState::Running) seen.detail = s.detail;
      else if (!seen.final) seen.detail = s.detail;
    } else if (const auto it = by_name_.find(rest.substr(slash + 1));
               it != by_name_.end() && runs_[it->second].remote && runs_[it->second].stage->host == from) {
      apply_proxy(runs_[it->second], s);
    }
  }

  // This host's running stages: readiness (a stdout line "ready"), exits, restarts by policy.
  void poll_local_stages(bool check_ready) {
    std::error_code ec;
    for (StageRun& r : runs_) {
      if (r.remote || r.state != RunState::Running) continue;
      if (check_ready && !r.ready && r.child->has_line("ready")) r.ready = true;
      const auto code = r.child->poll();
      if (!code) continue;
      r.code = code;
      r.state = RunState::Exited;
      r.ended = Clock::now();
      const RestartPolicy& policy = r.stage->restart;
      if (*code != 0 && policy.on_failure && r.restarts < policy.tries && !r.stopped_by_launcher) {
        // The failed incarnation's logs stay beside the new ones: <stage>.err.1, .err.2, ...
        const std::string base = logs_ + "/" + file_name(r.stage->name);
        ++r.restarts;
        for (const char* ext : {".out", ".err"}) fs::rename(base + ext, base + ext + "." + std::to_string(r.restarts), ec);
        const double backoff = policy.backoff_s * double(1 << std::min(r.restarts - 1, 20));
        r.state = RunState::Waiting;
        r.not_before = Clock::now() + std::chrono::milliseconds(int64_t(backoff * 1000));
        r.note = "restart " + std::to_string(r.restarts) + " of " + std::to_string(policy.tries);
        std::cerr << "hipode-launch: " << r.stage->name << " failed (" << runtime::describe_exit(*code)
                  << "); restarting it in " << fmt_number(backoff) << " s (restart " << r.restarts << " of "
                  << policy.tries << "; logs of the failed run: " << base << ".err." << r.restarts << ")" << std::endl;
        continue;
      }
      if (*code == 0) {
        std::cerr << "hipode-launch: " << r.stage->name << " finished (exit code 0, "
                  << fmt_number(std::round(r.seconds() * 10) / 10) << " s)" << std::endl;
      } else if (r.stage->required) {
        outcome_.exit_code = 1;
        outcome_.result = "failed";
        outcome_.failed_stage = r.stage->name;
        outcome_.message = "stage '" + r.stage->name + "' failed (" + runtime::describe_exit(*code) + "); the tail of " +
                           r.child->err_path() + ":\n" + r.child->stderr_tail(15);
      } else {
        std::cerr << "hipode-launch: optional stage " << r.stage->name << " failed (" << runtime::describe_exit(*code)
                  << "); going on" << std::endl;
      }
    }
  }

  // Other hosts: a required stage that failed there fails the pipeline here too; so does a
  // launcher that never came or fell silent (longer than host_timeout: a link cut shorter goes
  // unnoticed), and this host's discovery server exiting.
  void check_other_hosts() {
    for (StageRun& r : runs_) {
      if (!r.remote || outcome_.exit_code) continue;
      const bool failed = (r.state == RunState::Exited && *r.code != 0) || r.state == RunState::Skipped;
      if (!failed || r.failure_seen) continue;
      if (r.stage->required) {
        outcome_ = {1, "failed",
                    "stage '" + r.stage->name + "' on host " + r.stage->host + " " +
                        (r.state == RunState::Skipped ? "did not start (" + r.note + ")"
                                                      : (r.stopped_by_launcher ? "was stopped (" : "failed (") +
                                                            runtime::describe_exit(*r.code) + ")") +
                        "; its log is on " + r.stage->host + " under its launcher's run folder, logs/" +
                        file_name(r.stage->name) + ".err",
                    r.stage->name, nullptr};
      } else {
        std::cerr << "hipode-launch: optional stage " << r.stage->name << " on host " << r.stage->host
                  << " failed; going on" << std::endl;
        r.failure_seen = true;
      }
    }
    for (auto& [name, seen] : hosts_seen_) {
      if (outcome_.exit_code || seen.final) continue;
      bool unfinished = name == p_.discovery_host;
      for (const StageRun& r : runs_)
        unfinished |= r.remote && r.stage->host == name && r.state != RunState::Exited && r.state != RunState::Skipped;
      if (!unfinished) continue;
      const double silent = seconds_since(seen.seen ? seen.last : start_);
      if (silent > p_.host_timeout_s) {
        const Host* h = p_.find_host(name);
        outcome_ = {1, "failed",
                    seen.seen ? "host " + name + "'s launcher has been silent for " + fmt_number(std::round(silent)) +
                                    " s (host_timeout " + fmt_number(p_.host_timeout_s) +
                                    " s): it died, or the network to " + h->address + " is down"
                              : "host " + name + "'s launcher did not appear on the bus within host_timeout (" +
                                    fmt_number(p_.host_timeout_s) + " s): start `hipode-launch " + config_.description +
                                    " --host " + name + "` on " + h->address +
                                    " (same description, domain and network), or check that this host reaches it",
                    "", nullptr};
      }
    }
    if (discovery_ && !outcome_.exit_code)
      if (const auto code = discovery_->poll())
        outcome_ = {1, "failed",
                    "the discovery server exited (" + runtime::describe_exit(*code) + "); the tail of " +
                        discovery_->err_path() + ":\n" + discovery_->stderr_tail(15),
                    "", nullptr};
  }

  // Starts every waiting stage of this host whose dependencies are met (and whose restart backoff
  // is over); skips those whose dependencies failed.
  void start_ready_stages() {
    std::error_code ec;
    for (StageRun& r : runs_) {
      if (r.remote || r.state != RunState::Waiting) continue;
      bool startable = true;
      std::string blocked, waiting;
      for (const Dependency& d : r.stage->after) {
        const StageRun& dep = runs_[by_name_[d.stage]];
        const bool dep_failed = dep.state == RunState::Skipped || (dep.state == RunState::Exited && *dep.code != 0);
        const bool ok = dep.state == RunState::Exited ? *dep.code == 0 : (!d.until_done && dep.ready);
        if (dep_failed) blocked = d.stage;
        if (!ok) {
          startable = false;
          if (waiting.empty()) waiting = d.stage + (d.until_done ? " done" : " ready");
        }
      }
      if (!blocked.empty()) {
        r.state = RunState::Skipped;
        r.note = blocked + " failed";
        if (r.stage->required) {
          outcome_.exit_code = 1;
          outcome_.result = "failed";
          outcome_.failed_stage = r.stage->name;
          outcome_.message = "stage '" + r.stage->name + "' cannot start: '" + blocked + "', which it waits for, failed";
        }
        continue;
      }
      if (Clock::now() < r.not_before) continue;  // a restart's backoff
      r.note = waiting.empty() ? "" : "for " + waiting;
      if (!startable) continue;
      const std::string base = logs_ + "/" + file_name(r.stage->name);
      fs::create_directories(fs::path(base).parent_path(), ec);
      try {
        const std::vector<std::string> command = r.stage->command(config_.bin_dir, p_);
        std::vector<std::string> environment = r.stage->environment;
        // A stream writer that fails says it will be back, so its readers wait for its next incarnation.
        if (r.stage->restart.on_failure)
          environment.push_back("HIPODE_RESTARTS_LEFT=" + std::to_string(r.stage->restart.tries - r.restarts));
        // Its last status waits for the pipeline's status readers to match (bus/status.hpp), and a
        // learner's last report for the report readers (the dashboard).
        environment.push_back("HIPODE_STATUS_READERS=" + std::to_string(status_readers()));
        environment.push_back("HIPODE_REPORT_READERS=" + std::to_string(report_readers()));
        r.child = std::make_unique<runtime::ChildProcess>(
            command[0], std::vector<std::string>(command.begin() + 1, command.end()), base + ".out", base + ".err",
            r.stage->name,
            runtime::ChildOptions{.own_process_group = true, .environment = environment, .stop_with_parent = true});
      } catch (const std::exception& e) {
        r.state = RunState::Skipped;
        r.note = e.what();
        if (r.stage->required)
          outcome_ = {1, "failed", "stage '" + r.stage->name + "' cannot start: " + e.what(), r.stage->name, nullptr};
        continue;
      }
      r.state = RunState::Running;
      r.started = Clock::now();
      r.note.clear();
      std::cerr << "hipode-launch: started " << r.stage->name << " (pid " << r.child->pid() << ", " << r.stage->vendor
                << ")" << std::endl;
    }
  }

  // Until every stage has ended, or a failure, the timeout or a stop request ends the run.
  void loop() {
    if (config_.progress_in_place && p_.progress_every_s > 0) in_place_ = std::make_unique<InPlaceProgress>(std::cerr);
    // In place nothing scrolls: a redraw every second at least keeps the seconds column live.
    const double progress_s = in_place_ ? std::min(p_.progress_every_s, 1.0) : p_.progress_every_s;
    const auto every = std::chrono::milliseconds(int64_t(std::max(progress_s, 0.1) * 1000));
    auto next_progress = start_ + every;
    auto next_ready_check = start_;
    for (;;) {
      take_bus();
      if (const int sig = stop_.signal) {
        outcome_ = {4, "interrupted",
                    std::string("interrupted by ") + (sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "a signal"),
                    "", nullptr};
        break;
      }
      if (timed_out()) {
        outcome_ = {3, "timeout", "--timeout: still running after " + fmt_number(p_.timeout_s) + " s", "", nullptr};
        break;
      }
      const bool check_ready = Clock::now() >= next_ready_check;
      if (check_ready) next_ready_check = Clock::now() + 200ms;
      poll_local_stages(check_ready);
      check_other_hosts();
      if (outcome_.exit_code) break;
      start_ready_stages();
      if (outcome_.exit_code) break;
      bool all_finished = true;
      for (const StageRun& r : runs_) all_finished &= r.state == RunState::Exited || r.state == RunState::Skipped;
      launcher_state_ = "running";
      publish_proxies(false, msg::ComponentState::Running);
      if (all_finished) break;
      if (p_.progress_every_s > 0 && Clock::now() >= next_progress) {
        print_progress("");
        next_progress += every;
        if (next_progress < Clock::now()) next_progress = Clock::now() + every;
      } else if (in_place_ && in_place_->above.messages_since_draw()) {
        print_progress("");  // at once: the table below a message may be stale
      }
      std::this_thread::sleep_for(50ms);
    }
  }

  // The progress table with a heading: appended to stderr, or redrawn in place (cut to the
  // terminal's size, with bars).
  void print_progress(const std::string& note) {
    const std::string heading =
        "== " + p_.name + " at " + fmt_number(std::round(seconds_since(start_))) + " s" + note + " ==\n";
    if (!in_place_) {
      std::cerr << "\n" << heading << progress_table(runs_, others_, hosts_seen_, false).text() << std::flush;
      return;
    }
    if (const std::optional<TerminalSize> size = terminal_size(STDERR_FILENO))
      in_place_->table.set_terminal_size(size->columns, size->rows);
    in_place_->above.draw(heading + progress_table(runs_, others_, hosts_seen_, true).text());
  }

  // In place, the table of how every stage ended stays on screen above the summary.
  void leave_progress_on_screen() {
    if (!in_place_) return;
    print_progress(", " + outcome_.result);
    in_place_->above.release();
    in_place_.reset();
  }

  // Stops what still runs after a failure, tells the other hosts the last word (acknowledged
  // before the participant goes), keeps the discovery server until the other launchers have
  // ended (they still discover through it), and leaves the bus.
  void finish() {
    if (outcome_.exit_code != 0) {
      std::cerr << "hipode-launch: " << outcome_.message << std::endl;
      stop_all(runs_, p_.grace_s, stop_);
    }
    for (StageRun& r : runs_)
      if (r.state == RunState::Waiting) {
        r.state = RunState::Skipped;
        r.note = outcome_.result;
      }
    take_bus();
    if (proxy_writer_) {
      // A host not seen yet (this launcher failed early) still has until host_timeout to come and
      // hear why: wait for it before the last word.
      const auto until = start_ + std::chrono::milliseconds(int64_t(p_.host_timeout_s * 1000));
      launcher_state_ = outcome_.result;
      for (;;) {
        bool unseen = false;
        for (const auto& [name, seen] : hosts_seen_) unseen |= !seen.seen;
        if (!unseen || Clock::now() > until || stop_.count.load() >= 2) break;
        publish_proxies(false, msg::ComponentState::Running);
        take_bus();
        std::this_thread::sleep_for(100ms);
      }
      publish_proxies(true, outcome_.exit_code == 0 ? msg::ComponentState::Done : msg::ComponentState::Failed);
      proxy_writer_.wait_for_acknowledgments(5s);
    }
    if (discovery_) {
      const auto deadline = Clock::now() + std::chrono::milliseconds(int64_t(p_.host_timeout_s * 1000));
      for (;;) {
        take_bus();
        bool left = false;
        for (const auto& [name, seen] : hosts_seen_)
          left |= !seen.final && seen.seen && seconds_since(seen.last) < p_.host_timeout_s;
        if (!left || Clock::now() > deadline || stop_.count.load() >= 2) break;
        std::this_thread::sleep_for(100ms);
      }
      ::kill(-discovery_->pid(), SIGTERM);
      if (!discovery_->wait(std::chrono::milliseconds(int64_t(p_.grace_s * 1000)))) ::kill(-discovery_->pid(), SIGKILL);
      discovery_->wait(5s);
    }
    proxy_writer_ = {};
    liveness_writer_ = {};
    proxy_reader_ = {};
    liveness_reader_ = {};
    // Endpoints before their participant (Fast DDS crashes otherwise).
    status_reader_ = {};
    report_reader_ = {};
    participant_.reset();
  }

  // Every stage's result into summary.json and summary.md, and the table on stdout.
  RunReport summarize() {
    std::error_code ec;
    for (StageRun& r : runs_)
      if (r.child) r.result = parse_result(*r.child);
    const json curves = draw_every_learners_curve();
    std::vector<std::string> plots;
    for (auto it = fs::recursive_directory_iterator(p_.run_dir, ec); !ec && it != fs::recursive_directory_iterator();
         it.increment(ec))
      if (it->is_regular_file() && it->path().extension() == ".png") plots.push_back(it->path().string());
    std::sort(plots.begin(), plots.end());

    json summary{{"pipeline", p_.name},
                 {"host", host_.empty() ? json(nullptr) : json(host_)},
                 {"network", p_.network},
                 {"description", config_.description},
                 {"run_dir", p_.run_dir},
                 {"domain", p_.domain},
                 {"result", outcome_.result},
                 {"exit_code", outcome_.exit_code},
                 {"message", outcome_.message},
                 {"failed_stage", outcome_.failed_stage},
                 {"seconds", seconds_since(start_)},
                 {"plots", plots},
                 {"learning_curves", curves},
                 {"dashboard", dashboard_url_.empty() ? json(nullptr) : json(dashboard_url_)},
                 {"stages", json::array()}};
    for (const StageRun& r : runs_) {
      // A remote stage's command, logs and result are in its own host's summary.
      json s{{"name", r.stage->name},
             {"role", r.stage->role},
             {"exe", r.stage->exe},
             {"vendor", r.stage->vendor},
             {"host", r.stage->host.empty() ? json(nullptr) : json(r.stage->host)},
             {"remote", r.remote},
             {"required", r.stage->required},
             {"restarts", r.restarts},
             {"state", r.process_state()},
             {"exit_code", r.code ? json(*r.code) : json(nullptr)},
             {"pid", r.child ? json(r.child->pid()) : json(nullptr)},
             {"seconds", r.seconds()},
             {"command", r.stage->command(config_.bin_dir, p_)},
             {"stdout", logs_ + "/" + file_name(r.stage->name) + ".out"},
             {"stderr", logs_ + "/" + file_name(r.stage->name) + ".err"},
             {"result", r.result}};
      if (r.state == RunState::Skipped) s["not_started_because"] = r.note;
      if (r.status) {
        s["last_status"] = {{"component", r.status->component_name}, {"state", msg::to_string(r.status->state)},
                            {"detail", r.status->detail},        {"items_in", r.status->items_in},
                            {"items_out", r.status->items_out}};
      }
      if (r.report) {
        s["last_report"] = {{"learner", r.report->learner},
                            {"step", r.report->step},
                            {"normalized_score", r.report->normalized_score},
                            {"best_normalized_score", r.report->best_normalized_score},
                            {"eval_return_mean", r.report->eval_return_mean}};
      }
      summary["stages"].push_back(s);
    }
    {
      std::ofstream out(p_.run_dir + "/summary.json");
      out << summary.dump(2) << "\n";
    }
    const Table table = summary_table(runs_);
    const std::string seconds = fmt_number(std::round(seconds_since(start_) * 10) / 10);
    {
      std::ofstream md(p_.run_dir + "/summary.md");
      md << "# " << p_.name << ": " << outcome_.result << "\n\n"
         << "Run folder `" << p_.run_dir << "`, description `" << config_.description << "`, domain " << p_.domain
         << ", " << seconds << " s.\n\n";
      if (!outcome_.message.empty()) md << "```\n" << outcome_.message << "\n```\n\n";
      md << table.markdown() << "\n";
      if (!curves.is_null())
        md << "Learning curves of every learner (" << curves.at("learners").size() << "): [learning_curves.png]("
           << "learning_curves.png)\n\n";
      if (!plots.empty()) {
        md << "Plots:\n\n";
        for (const std::string& f : plots) md << "- `" << f << "`\n";
      }
    }
    std::cout << "\n== " << p_.name << ": " << outcome_.result << " after " << seconds << " s ==\n"
              << table.text() << "results: " << p_.run_dir << "/summary.json, " << p_.run_dir
              << "/summary.md; logs: " << logs_ << "/<stage>.{out,err}\n";
    if (!curves.is_null())
      std::cout << "learning curves: " << curves.at("png").get<std::string>() << " (" << curves.at("learners").size()
                << " learners)\n";
    if (plots.empty()) std::cout << "plots: none (*.png under " << p_.run_dir << ")\n";
    else
      std::cout << "plots: " << plots.size() << " files (*.png) under " << p_.run_dir << ", e.g. " << plots.front()
                << "\n";
    std::cout << std::flush;
    if (outcome_.exit_code != 0)  // the reason again, last, so it is what a terminal or CI log ends with
      std::cerr << "hipode-launch: " << outcome_.result << ": " << outcome_.message.substr(0, outcome_.message.find('\n'))
                << " (logs: " << logs_ << ")" << std::endl;
    RunReport report = outcome_;
    report.summary = std::move(summary);
    return report;
  }

  // <run_dir>/learning_curves.png of every learner of this host that evaluated (its run folder
  // from its result, else its --run-dir). What summary.json says of it: {png, learners}, or null
  // when there was no curve (or it could not be drawn: said on stderr).
  json draw_every_learners_curve() const {
    std::vector<LearnerCurve> curves;
    std::vector<std::string> tasks;
    for (const StageRun& r : runs_) {
      if (r.remote) continue;
      std::string dir;
      if (is_learner(r) && r.result.contains("run_dir") && r.result["run_dir"].is_string()) dir = r.result["run_dir"];
      if (dir.empty() && fs::path(r.stage->exe).filename() == "hipode-learn")
        for (size_t i = 0; i + 1 < r.stage->args.size(); ++i)
          if (r.stage->args[i] == "--run-dir") dir = r.stage->args[i + 1];
      if (dir.empty()) continue;
      if (std::optional<LearnerCurve> curve = read_learner_curve(r.stage->name, dir)) {
        if (!curve->task.empty() && std::find(tasks.begin(), tasks.end(), curve->task) == tasks.end())
          tasks.push_back(curve->task);
        curves.push_back(std::move(*curve));
      }
    }
    if (curves.empty()) return nullptr;
    std::string on;
    for (const std::string& t : tasks) on += (on.empty() ? " on " : ", ") + t;
    const std::string png = p_.run_dir + "/learning_curves.png";
    try {
      draw_learning_curves(png, p_.name + ": every learner's D4RL normalized score" + on, curves);
    } catch (const std::exception& e) {
      std::cerr << "hipode-launch: cannot draw the learning curves: " << e.what() << std::endl;
      return nullptr;
    }
    json learners = json::array();
    for (const LearnerCurve& c : curves) learners.push_back(c.name);
    return {{"png", png}, {"learners", learners}};
  }

  const Pipeline& p_;
  const RunnerConfig& config_;
  const std::string host_;
  const bool dataset_here_;
  const StopRequest& stop_;
  const std::string logs_;
  const std::string self_name_;
  Clock::time_point start_ = Clock::now();
  RunReport outcome_;
  std::unique_ptr<runtime::ChildProcess> discovery_;
  std::unique_ptr<runtime::ChildProcess> dashboard_;
  std::string dashboard_url_;
  std::unique_ptr<bus::Participant> participant_;
  bus::Reader<msg::ComponentStatus> status_reader_;
  bus::Reader<msg::LearnerReport> report_reader_;
  bus::Writer<msg::ComponentStatus> proxy_writer_, liveness_writer_;  // with hosts: this host, for the others
  bus::Reader<msg::ComponentStatus> proxy_reader_, liveness_reader_;  // with hosts: the others
  std::vector<StageRun> runs_;
  std::map<std::string, size_t> by_name_;
  std::map<std::string, HostSeen> hosts_seen_;
  std::map<std::string, msg::ComponentStatus> published_;  // the proxies as last written
  std::string launcher_state_ = "starting";
  Clock::time_point next_self_;
  std::map<std::string, msg::ComponentStatus> others_;     // components on the bus we did not start
  std::map<std::string, msg::LearnerReport> reports_;      // by learner name
  std::map<std::string, std::string> component_stage_;     // component name -> stage name
  std::vector<msg::ComponentStatus> statuses_;
  std::vector<msg::LearnerReport> new_reports_;
  std::unique_ptr<InPlaceProgress> in_place_;  // while the loop runs, with progress_in_place on stderr
};

}  // namespace

PipelineRunner::PipelineRunner(Pipeline pipeline, RunnerConfig config)
    : pipeline_(std::move(pipeline)), config_(std::move(config)) {
  const Pipeline& p = pipeline_;
  const std::string& host = config_.host;
  const std::string& description = config_.description;
  // Hosts: one launcher per host, each with --host; all of them follow the whole pipeline on the bus.
  if (!p.hosts.empty()) {
    std::string names;
    for (const Host& h : p.hosts) names += (names.empty() ? "" : ", ") + h.name;
    if (host.empty() && !config_.dry_run)
      throw PipelineError(description + " places its stages on hosts (" + names + "): run `hipode-launch " +
                          description + " --host NAME` on each of them (--dry-run without --host prints every host's " +
                          "commands)");
    if (!host.empty() && !p.find_host(host))
      throw PipelineError("--host " + host + " is none of the hosts of " + description + " (" + names + ")");
    if (config_.no_bus && !config_.dry_run)
      throw PipelineError("--no-bus with hosts: the launchers of the hosts follow each other on the bus");
  } else if (!host.empty()) {
    throw PipelineError("--host " + host + ", but " + description +
                        " has no hosts (add hosts: {NAME: ADDRESS, ...} and host: NAME to every stage)");
  }
  if (p.network.rfind("discovery-server=", 0) == 0 && p.status_vendor != "fastdds")
    throw PipelineError(description + ": the launcher's participant (status_vendor or --dds " + p.status_vendor +
                        ") cannot join a Fast DDS discovery server; use status_vendor: fastdds (or --dds fastdds), or " +
                        "network: peers");
  // With hosts, the dataset is made only where a stage names it in its args (the producer's host).
  dataset_here_ = p.hosts.empty() || host.empty();
  for (const Stage& s : p.stages)
    if (p.hosts.empty() || s.host == host)
      for (const std::string& a : s.args) dataset_here_ |= !p.dataset.empty() && a.find(p.dataset) != std::string::npos;
  if (const std::string why = p.security_problem(); !why.empty()) throw PipelineError(description + ": " + why);
}

void PipelineRunner::print_commands(std::ostream& out) const {
  const Pipeline& p = pipeline_;
  const std::string& host = config_.host;
  out << "# pipeline " << p.name << " (" << config_.description << "), domain " << p.domain << ", run dir " << p.run_dir
      << "\n";
  if (!p.dataset.empty() && dataset_here_) {
    out << "# dataset " << p.dataset << (fs::exists(p.dataset) ? " (exists)" : " (missing)") << "\n";
    if (!p.dataset_make.empty() && !fs::exists(p.dataset)) {
      std::vector<std::string> make = p.dataset_make;
      make[0] = find_program(make[0], config_.bin_dir);
      out << shell_join(make) << "\n";
    }
  }
  if (!p.security_dir.empty()) {
    const std::vector<std::string> missing = missing_identities(p, host);
    out << "# DDS Security from " << p.security_dir
        << (missing.empty() ? "" : ", missing identities " + shell_join(missing)) << "\n";
    if (!missing.empty() && !p.security_make.empty()) {
      std::vector<std::string> make = p.security_make;
      make.push_back(p.security_dir);
      make.insert(make.end(), missing.begin(), missing.end());
      out << shell_join(make) << "\n";
    }
  }
  if (!p.network.empty()) out << "# network " << p.network << "\n";
  for (const Host& h : p.hosts) {
    if (!host.empty() && h.name != host) continue;
    out << "# host " << h.name << " (" << h.address << "): hipode-launch " << config_.description << " --host " << h.name
        << "\n";
    if (h.name == p.discovery_host)
      out << shell_join(p.discovery_command(bus::BusConfig::from_environment().qos_dir)) << "\n";
  }
  for (const Stage& s : p.stages) {
    if (!host.empty() && s.host != host) continue;
    out << "# stage " << s.name << " (" << (s.host.empty() ? "" : "on " + s.host + ", ") << s.role << ", " << s.vendor
        << (s.required ? "" : ", optional");
    for (const Dependency& d : s.after) out << ", after " << d.stage << (d.until_done ? " is done" : " is ready");
    out << ")\n";
    for (const std::string& e : s.environment) out << shell_join({e}) << " ";
    out << shell_join(s.command(config_.bin_dir, p)) << "\n";
  }
}

RunReport PipelineRunner::run(const StopRequest& stop) {
  Run run(pipeline_, config_, dataset_here_, stop);
  return run.run();
}

}  // namespace hipode::launch
