// hipode-launch: runs a pipeline description (deploy/pipelines/*.yaml; schema in
// deploy/README.md). Every stage is its own process (own process group) with stdout/stderr in
// <run_dir>/logs/<stage>.{out,err} and `--dds <vendor> --domain <domain>` before its args.
// The launcher joins the bus itself and reads hipode/status and hipode/learner_report for a
// progress table of the whole pipeline on stderr (process state for stages that publish no
// status). It stops everything (SIGTERM, SIGKILL after the grace period) on SIGINT/SIGTERM, when
// a required stage fails and at --timeout. At the end it reads the JSON object each stage
// printed as its last stdout line into <run_dir>/summary.json and prints a summary table
// (also <run_dir>/summary.md).
// With hosts (deploy/README.md), one launcher per host (--host NAME) starts that host's stages and
// follows the others' on hipode/status, where each launcher publishes its stages' process states;
// every launcher ends when the whole pipeline has ended, with the same exit code.
// Exit code: 0 every required stage exited 0; 1 a required stage failed (or could not start
// because a stage it waits for failed, or the dataset could not be made); 2 bad description or
// arguments; 3 --timeout; 4 interrupted (SIGINT/SIGTERM).
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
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
#include "pipeline.hpp"
#include "runtime/child_process.hpp"

using namespace hipode;
using namespace std::chrono_literals;
using nlohmann::json;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

std::atomic<int> g_signal{0};
std::atomic<int> g_signal_count{0};
extern "C" void on_signal(int sig) {
  g_signal = sig;
  g_signal_count.fetch_add(1);
}

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::string self_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : exe.parent_path().string();
}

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
                  const std::string& bin_dir, double grace_s, const std::function<bool()>& timed_out) {
  const std::string program = find_program(make[0], bin_dir);
  make.erase(make.begin());
  try {
    runtime::ChildProcess maker(program, make, logs + "/" + what + ".out", logs + "/" + what + ".err", what,
                                {.own_process_group = true, .environment = {}, .stop_with_parent = true});
    std::optional<int> code;
    while (!(code = maker.wait(100ms))) {
      if (g_signal || timed_out()) {
        ::kill(-maker.pid(), SIGTERM);
        if (!maker.wait(std::chrono::milliseconds(int64_t(grace_s * 1000)))) ::kill(-maker.pid(), SIGKILL);
        maker.wait(5s);
        std::cerr << "hipode-launch: " << (g_signal ? "interrupted" : "timed out") << " while making the " << what
                  << std::endl;
        return g_signal ? 4 : 3;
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
std::vector<std::string> missing_identities(const launch::Pipeline& p, const std::string& host) {
  std::vector<std::string> missing;
  if (p.security_dir.empty()) return missing;
  const auto check = [&](const std::string& name, const std::string& role) {
    const std::string entry = name + "=" + role;
    if (!fs::exists(p.security_dir + "/identities/" + name + "/cert.pem") &&
        std::find(missing.begin(), missing.end(), entry) == missing.end())
      missing.push_back(entry);
  };
  check(launch::kLauncherIdentity, "launcher");
  for (const launch::Stage& s : p.stages)
    if (s.bus && (p.hosts.empty() || s.host == host)) check(s.identity(), s.security_role());
  return missing;
}

enum class RunState { Waiting, Running, Exited, Skipped };

struct StageRun {
  const launch::Stage* stage = nullptr;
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

Table progress_table(const std::vector<StageRun>& runs, const std::map<std::string, msg::ComponentStatus>& others,
                     const std::map<std::string, HostSeen>& hosts) {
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
  return t;
}

// ---- the run ---------------------------------------------------------------------------------

struct Outcome {
  int exit_code = 0;
  std::string result = "ok";  // ok | failed | timeout | interrupted
  std::string message;
  std::string failed_stage;
};

// SIGTERM to every running stage (its process group), SIGKILL to those left after `grace`.
void stop_all(std::vector<StageRun>& runs, double grace_s) {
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
    if (!escalated && (Clock::now() > deadline || g_signal_count.load() >= 2)) {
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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Run a hipode pipeline: every stage of the description (deploy/pipelines/*.yaml) as its own process, a progress "
      "table of the whole pipeline from the bus, a summary of every stage's results at the end."};
  std::string pipeline_path, run_dir, bin_dir = self_dir(), status_vendor, host;
  std::vector<std::string> overrides;
  bool dry_run = false, no_bus = false, quiet = false;
  double timeout_s = -1, grace_s = -1, progress_s = -1;
  app.add_option("pipeline", pipeline_path, "the pipeline description (YAML)")->required()->check(CLI::ExistingFile);
  app.add_option("--run-dir", run_dir, "the run folder (default: <run_root>/<name>-<UTC time>)");
  app.add_option("--set", overrides,
                 "override a value of the description: name=, domain=, dataset.path=, <var>=, stages.<stage>.<field>= "
                 "(repeatable)")
      ->take_all();
  app.add_flag("--dry-run", dry_run, "print the resolved commands and exit");
  app.add_option("--timeout", timeout_s, "stop everything after this many seconds (0: never; default: the description's)");
  app.add_option("--grace", grace_s, "seconds between SIGTERM and SIGKILL when stopping (default: the description's)");
  app.add_option("--progress-every", progress_s, "seconds between progress tables on stderr (0: none)");
  app.add_option("--bin-dir", bin_dir, "where the stages' executables are")->capture_default_str();
  app.add_option("--dds", status_vendor, "vendor of the launcher's own participant (default: the description's status_vendor)")
      ->check(CLI::IsMember({"fastdds", "cyclone"}));
  app.add_flag("--no-bus", no_bus, "do not join the bus (progress from process states only; not with --host)");
  app.add_option("--host", host,
                 "this machine's name in the description's hosts: start its stages only, follow the others' on the "
                 "bus, end when the whole pipeline has ended (run one launcher per host)");
  app.add_flag("--quiet,-q", quiet, "no progress tables");
  CLI11_PARSE(app, argc, argv);

  launch::Pipeline p;
  try {
    p = launch::load_pipeline(pipeline_path, overrides, run_dir, bin_dir);
  } catch (const launch::PipelineError& e) {
    std::cerr << "hipode-launch: " << e.what() << std::endl;
    return 2;
  }
  if (timeout_s >= 0) p.timeout_s = timeout_s;
  if (grace_s >= 0) p.grace_s = grace_s;
  if (progress_s >= 0) p.progress_every_s = progress_s;
  if (quiet) p.progress_every_s = 0;
  if (!status_vendor.empty()) p.status_vendor = status_vendor;
  run_dir = p.run_dir;
  // Hosts: one launcher per host, each with --host; all of them follow the whole pipeline on the bus.
  if (!p.hosts.empty()) {
    std::string names;
    for (const launch::Host& h : p.hosts) names += (names.empty() ? "" : ", ") + h.name;
    if (host.empty() && !dry_run) {
      std::cerr << "hipode-launch: " << pipeline_path << " places its stages on hosts (" << names
                << "): run `hipode-launch " << pipeline_path << " --host NAME` on each of them (--dry-run without "
                << "--host prints every host's commands)" << std::endl;
      return 2;
    }
    if (!host.empty() && !p.find_host(host)) {
      std::cerr << "hipode-launch: --host " << host << " is none of the hosts of " << pipeline_path << " (" << names
                << ")" << std::endl;
      return 2;
    }
    if (no_bus && !dry_run) {
      std::cerr << "hipode-launch: --no-bus with hosts: the launchers of the hosts follow each other on the bus"
                << std::endl;
      return 2;
    }
  } else if (!host.empty()) {
    std::cerr << "hipode-launch: --host " << host << ", but " << pipeline_path
              << " has no hosts (add hosts: {NAME: ADDRESS, ...} and host: NAME to every stage)" << std::endl;
    return 2;
  }
  if (p.network.rfind("discovery-server=", 0) == 0 && p.status_vendor != "fastdds") {
    std::cerr << "hipode-launch: " << pipeline_path << ": the launcher's participant (status_vendor or --dds "
              << p.status_vendor << ") cannot join a Fast DDS discovery server; use status_vendor: fastdds (or --dds "
              << "fastdds), or network: peers" << std::endl;
    return 2;
  }
  const auto is_local = [&](const launch::Stage& s) { return p.hosts.empty() || s.host == host; };
  // With hosts, the dataset is made only where a stage names it in its args (the producer's host).
  bool dataset_here = p.hosts.empty() || host.empty();
  for (const launch::Stage& s : p.stages)
    if (is_local(s))
      for (const std::string& a : s.args) dataset_here |= !p.dataset.empty() && a.find(p.dataset) != std::string::npos;
  if (const std::string why = p.security_problem(); !why.empty()) {
    std::cerr << "hipode-launch: " << pipeline_path << ": " << why << std::endl;
    return 2;
  }

  if (dry_run) {
    std::cout << "# pipeline " << p.name << " (" << pipeline_path << "), domain " << p.domain << ", run dir " << run_dir
              << "\n";
    if (!p.dataset.empty() && dataset_here) {
      std::cout << "# dataset " << p.dataset << (fs::exists(p.dataset) ? " (exists)" : " (missing)") << "\n";
      if (!p.dataset_make.empty() && !fs::exists(p.dataset)) {
        std::vector<std::string> make = p.dataset_make;
        make[0] = find_program(make[0], bin_dir);
        std::cout << launch::shell_join(make) << "\n";
      }
    }
    if (!p.security_dir.empty()) {
      const std::vector<std::string> missing = missing_identities(p, host);
      std::cout << "# DDS Security from " << p.security_dir
                << (missing.empty() ? "" : ", missing identities " + launch::shell_join(missing)) << "\n";
      if (!missing.empty() && !p.security_make.empty()) {
        std::vector<std::string> make = p.security_make;
        make.push_back(p.security_dir);
        make.insert(make.end(), missing.begin(), missing.end());
        std::cout << launch::shell_join(make) << "\n";
      }
    }
    if (!p.network.empty()) std::cout << "# network " << p.network << "\n";
    for (const launch::Host& h : p.hosts) {
      if (!host.empty() && h.name != host) continue;
      std::cout << "# host " << h.name << " (" << h.address << "): hipode-launch " << pipeline_path << " --host " << h.name
                << "\n";
      if (h.name == p.discovery_host) std::cout << launch::shell_join(p.discovery_command()) << "\n";
    }
    for (const launch::Stage& s : p.stages) {
      if (!host.empty() && s.host != host) continue;
      std::cout << "# stage " << s.name << " (" << (s.host.empty() ? "" : "on " + s.host + ", ") << s.role << ", "
                << s.vendor << (s.required ? "" : ", optional");
      for (const launch::Dependency& d : s.after) std::cout << ", after " << d.stage << (d.until_done ? " is done" : " is ready");
      std::cout << ")\n";
      for (const std::string& e : s.environment) std::cout << launch::shell_join({e}) << " ";
      std::cout << launch::shell_join(s.command(bin_dir, p)) << "\n";
    }
    return 0;
  }

  for (const launch::Stage& s : p.stages)
    if (is_local(s) && ::access(s.program(bin_dir).c_str(), X_OK) != 0) {
      std::cerr << "hipode-launch: stage '" << s.name << "': no executable " << s.program(bin_dir)
                << " (build it: cmake --build build --target " << s.exe << ")" << std::endl;
      return 2;
    }

  const std::string logs = run_dir + "/logs";
  std::error_code ec;
  fs::create_directories(logs, ec);
  if (ec) {
    std::cerr << "hipode-launch: cannot make " << logs << ": " << ec.message() << std::endl;
    return 2;
  }
  fs::copy_file(pipeline_path, run_dir + "/pipeline.yaml", fs::copy_options::overwrite_existing, ec);
  {
    std::ofstream resolved(run_dir + "/pipeline.resolved.yaml");
    resolved << "# " << pipeline_path << " as hipode-launch ran it (overrides and substitutions applied)\n"
             << p.resolved << "\n";
  }

  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGHUP, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);

  const auto start = Clock::now();
  const auto timed_out = [&] { return p.timeout_s > 0 && seconds_since(start) > p.timeout_s; };
  Outcome outcome;
  std::cerr << "hipode-launch: pipeline '" << p.name << "', " << p.stages.size() << " stages, domain " << p.domain
            << (host.empty() ? "" : ", host " + host) << (p.network.empty() ? "" : ", network " + p.network)
            << ", run folder " << run_dir << std::endl;

  // The dataset, made if missing.
  if (dataset_here && !p.dataset.empty() && !fs::exists(p.dataset)) {
    if (p.dataset_make.empty()) {
      std::cerr << "hipode-launch: dataset " << p.dataset << " does not exist and the description has no dataset.make"
                << std::endl;
      return 1;
    }
    std::cerr << "hipode-launch: making dataset " << p.dataset << ": " << launch::shell_join(p.dataset_make) << std::endl;
    if (const int code = run_make_step(p.dataset_make, "dataset", logs, bin_dir, p.grace_s, timed_out); code != 0)
      return code;
    if (!fs::exists(p.dataset)) {
      std::cerr << "hipode-launch: making the dataset exited 0 but did not make " << p.dataset << " (log " << logs
                << "/dataset.err)" << std::endl;
      return 1;
    }
    std::cerr << "hipode-launch: dataset made in " << fmt_number(std::round(seconds_since(start) * 10) / 10) << " s"
              << std::endl;
  }

  // DDS Security: the identities that are missing, made if the description says how.
  if (const std::vector<std::string> missing = missing_identities(p, host); !missing.empty()) {
    if (p.security_make.empty()) {
      std::cerr << "hipode-launch: no DDS Security identity for " << launch::shell_join(missing) << " in "
                << p.security_dir << " (make them: deploy/make-security.sh " << p.security_dir << " "
                << launch::shell_join(missing) << ", or give the description's security a make command)" << std::endl;
      return 1;
    }
    std::vector<std::string> make = p.security_make;
    make.push_back(p.security_dir);
    make.insert(make.end(), missing.begin(), missing.end());
    std::cerr << "hipode-launch: making DDS Security identities: " << launch::shell_join(make) << std::endl;
    if (const int code = run_make_step(make, "security", logs, bin_dir, p.grace_s, timed_out); code != 0) return code;
    if (const std::vector<std::string> still = missing_identities(p, host); !still.empty()) {
      std::cerr << "hipode-launch: security.make exited 0 but made no identity for " << launch::shell_join(still)
                << " (log " << logs << "/security.err)" << std::endl;
      return 1;
    }
  }

  // The Fast DDS discovery server the description places on this host, before any participant.
  std::unique_ptr<runtime::ChildProcess> discovery;
  if (!host.empty() && host == p.discovery_host) {
    std::vector<std::string> command = p.discovery_command();
    const std::string program = find_program(command[0], bin_dir);
    command.erase(command.begin());
    try {
      discovery = std::make_unique<runtime::ChildProcess>(
          program, command, logs + "/discovery-server.out", logs + "/discovery-server.err", "discovery-server",
          runtime::ChildOptions{.own_process_group = true, .environment = {}, .stop_with_parent = true});
    } catch (const std::exception& e) {
      std::cerr << "hipode-launch: cannot start the discovery server (" << program << ", Debian package fastdds-tools): "
                << e.what() << std::endl;
      return 1;
    }
    if (const auto code = discovery->wait(500ms)) {
      std::cerr << "hipode-launch: the discovery server `" << launch::shell_join(p.discovery_command()) << "` exited at once ("
                << runtime::describe_exit(*code) << "; is the address on this host, the port free?):\n"
                << discovery->stderr_tail(15) << discovery->stdout_text() << std::endl;
      return 1;
    }
    std::cerr << "hipode-launch: started the discovery server (pid " << discovery->pid() << "): "
              << launch::shell_join(p.discovery_command()) << std::endl;
  }

  // The launcher's own participant: status and learner reports of every stage.
  std::unique_ptr<bus::Participant> participant;
  bus::Reader<msg::ComponentStatus> status_reader;
  bus::Reader<msg::LearnerReport> report_reader;
  bus::Writer<msg::ComponentStatus> proxy_writer, liveness_writer;  // with hosts: this host, for the others
  bus::Reader<msg::ComponentStatus> proxy_reader, liveness_reader;  // with hosts: the others
  if (!no_bus) {
    try {
      bus::BusConfig config = bus::BusConfig::from_environment();
      config.vendor = *bus::parse_vendor(p.status_vendor);
      config.domain_id = p.domain;
      if (!p.network.empty()) config.network = bus::parse_network(p.network);
      config.participant_name = host.empty() ? "hipode-launch" : "hipode-launch/" + host;
      if (!p.security_dir.empty()) {
        config.security_dir = p.security_dir;
        config.identity = launch::kLauncherIdentity;
      }
      participant = bus::make_participant(config);
      status_reader = participant->reader<msg::ComponentStatus>(bus::kStatusTopic, "status");
      report_reader = participant->reader<msg::LearnerReport>(bus::kLearnerReportTopic, "status");
      if (!host.empty()) {
        proxy_writer = participant->writer<msg::ComponentStatus>(kLaunchStates, "stream_feedback");
        proxy_reader = participant->reader<msg::ComponentStatus>(kLaunchStates, "stream_feedback");
        liveness_writer = participant->writer<msg::ComponentStatus>(kLaunchLiveness, "heartbeat");
        liveness_reader = participant->reader<msg::ComponentStatus>(kLaunchLiveness, "heartbeat");
      }
    } catch (const std::exception& e) {
      if (!host.empty()) {
        std::cerr << "hipode-launch: cannot join the bus, which a launcher with --host needs to follow the other "
                  << "hosts: " << e.what() << std::endl;
        return 1;
      }
      std::cerr << "hipode-launch: not on the bus (" << e.what() << "); progress from process states only" << std::endl;
      participant.reset();
    }
  }

  std::vector<StageRun> runs(p.stages.size());
  std::map<std::string, size_t> by_name;
  for (size_t i = 0; i < p.stages.size(); ++i) {
    runs[i].stage = &p.stages[i];
    runs[i].remote = !is_local(p.stages[i]);
    by_name[p.stages[i].name] = i;
  }
  // The other hosts' launchers (those with stages, and the discovery server's).
  std::map<std::string, HostSeen> hosts_seen;
  for (const launch::Stage& s : p.stages)
    if (!is_local(s)) hosts_seen[s.host];
  if (!p.discovery_host.empty() && p.discovery_host != host) hosts_seen[p.discovery_host];
  std::map<std::string, msg::ComponentStatus> published;  // the proxies as last written
  std::string launcher_state = "starting";
  auto next_self = Clock::now();
  const std::string self_name = kLauncherPrefix + host;
  const auto publish_proxies = [&](bool final_word, msg::ComponentState self_state) {
    if (!proxy_writer) return;
    try {
      for (const StageRun& r : runs) {
        if (r.remote) continue;
        msg::ComponentStatus s = proxy_status(r);
        auto it = published.find(s.component_name);
        if (it != published.end() && it->second.state == s.state && it->second.detail == s.detail &&
            it->second.items_in == s.items_in && it->second.pid == s.pid)
          continue;
        s.time_ns = uint64_t(std::chrono::steady_clock::now().time_since_epoch().count());
        proxy_writer.write(s);
        published[s.component_name] = s;
      }
      if (final_word || Clock::now() >= next_self) {
        msg::ComponentStatus self;
        self.component_name = self_name;
        self.role = "launcher";
        self.vendor = p.status_vendor;
        self.pid = int32_t(::getpid());
        self.state = self_state;
        self.detail = launcher_state;
        self.time_ns = uint64_t(std::chrono::steady_clock::now().time_since_epoch().count());
        liveness_writer.write(self);
        if (final_word) proxy_writer.write(self);
        next_self = Clock::now() + 1s;
      }
    } catch (const std::exception& e) {
      std::cerr << "hipode-launch: cannot publish this host's stage states: " << e.what() << std::endl;
    }
  };
  std::map<std::string, msg::ComponentStatus> others;    // components on the bus we did not start
  std::map<std::string, msg::LearnerReport> reports;      // by learner name
  std::map<std::string, std::string> component_stage;     // component name -> stage name
  std::vector<msg::ComponentStatus> statuses;
  std::vector<msg::LearnerReport> new_reports;

  const auto take_bus = [&] {
    if (!participant) return;
    statuses.clear();
    if (proxy_reader) proxy_reader.take(statuses);
    if (liveness_reader) liveness_reader.take(statuses);
    status_reader.take(statuses);
    for (msg::ComponentStatus& s : statuses) {
      if (s.role == "launcher" && s.component_name.rfind(kLauncherPrefix, 0) == 0) {
        // Another host's launcher: itself (hipode-launch/<host>) or one of its stages (.../<stage>).
        const std::string rest = s.component_name.substr(std::string(kLauncherPrefix).size());
        const size_t slash = rest.find('/');
        const std::string from = rest.substr(0, slash);
        if (from == host || !hosts_seen.count(from)) {
          if (from == host && slash == std::string::npos && s.pid != int32_t(::getpid()) && !host.empty())
            std::cerr << "hipode-launch: another launcher (pid " << s.pid << ") says it is host " << host
                      << " too; only one may run per host" << std::endl;
          continue;
        }
        HostSeen& seen = hosts_seen[from];
        if (!seen.seen) published.clear();  // a new host: it has missed what was written before
        seen.seen = true;
        seen.last = Clock::now();
        if (slash == std::string::npos) {
          // The last word comes reliably; a liveness sample that overtook it does not undo it.
          seen.final |= s.state == msg::ComponentState::Done || s.state == msg::ComponentState::Failed;
          if (seen.final && s.state != msg::ComponentState::Running) seen.detail = s.detail;
          else if (!seen.final) seen.detail = s.detail;
        } else if (const auto it = by_name.find(rest.substr(slash + 1));
                   it != by_name.end() && runs[it->second].remote && runs[it->second].stage->host == from) {
          apply_proxy(runs[it->second], s);
        }
        continue;
      }
      std::optional<size_t> match;
      // A remote stage by name first: its pid means nothing here (and may be a local child's).
      if (by_name.count(s.component_name) && runs[by_name[s.component_name]].remote) match = by_name[s.component_name];
      for (size_t i = 0; !match && i < runs.size(); ++i)
        if (runs[i].child && runs[i].child->pid() == s.pid) match = i;
      if (!match && by_name.count(s.component_name)) match = by_name[s.component_name];
      if (match) {
        component_stage[s.component_name] = runs[*match].stage->name;
        if (s.state == msg::ComponentState::Running || s.state == msg::ComponentState::Done) runs[*match].ready = true;
        runs[*match].status = std::move(s);
      } else {
        others[s.component_name] = std::move(s);
      }
    }
    new_reports.clear();
    report_reader.take(new_reports);
    for (msg::LearnerReport& r : new_reports) reports[r.learner] = std::move(r);
    for (auto& [learner, report] : reports) {
      std::string stage = learner;
      if (component_stage.count(learner)) stage = component_stage[learner];
      if (by_name.count(stage)) runs[by_name[stage]].report = report;
    }
  };

  auto next_progress = start + std::chrono::milliseconds(int64_t(std::max(p.progress_every_s, 0.1) * 1000));
  auto next_ready_check = start;
  for (;;) {
    take_bus();
    if (g_signal) {
      outcome = {4, "interrupted", std::string("interrupted by ") + (g_signal == SIGINT ? "SIGINT" : g_signal == SIGTERM ? "SIGTERM" : "a signal"), ""};
      break;
    }
    if (timed_out()) {
      outcome = {3, "timeout", "--timeout: still running after " + fmt_number(p.timeout_s) + " s", ""};
      break;
    }
    // Readiness: a stdout line "ready" (bus status Running/Done is taken above).
    const bool check_ready = Clock::now() >= next_ready_check;
    if (check_ready) next_ready_check = Clock::now() + 200ms;
    // Exits.
    for (StageRun& r : runs) {
      if (r.remote || r.state != RunState::Running) continue;
      if (check_ready && !r.ready && r.child->has_line("ready")) r.ready = true;
      if (const auto code = r.child->poll()) {
        r.code = code;
        r.state = RunState::Exited;
        r.ended = Clock::now();
        const launch::RestartPolicy& policy = r.stage->restart;
        if (*code != 0 && policy.on_failure && r.restarts < policy.tries && !r.stopped_by_launcher) {
          // The failed incarnation's logs stay beside the new ones: <stage>.err.1, .err.2, ...
          const std::string base = logs + "/" + file_name(r.stage->name);
          ++r.restarts;
          for (const char* ext : {".out", ".err"})
            fs::rename(base + ext, base + ext + "." + std::to_string(r.restarts), ec);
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
          outcome.exit_code = 1;
          outcome.result = "failed";
          outcome.failed_stage = r.stage->name;
          outcome.message = "stage '" + r.stage->name + "' failed (" + runtime::describe_exit(*code) + "); the tail of " +
                            r.child->err_path() + ":\n" + r.child->stderr_tail(15);
        } else {
          std::cerr << "hipode-launch: optional stage " << r.stage->name << " failed (" << runtime::describe_exit(*code)
                    << "); going on" << std::endl;
        }
      }
    }
    // Other hosts: a required stage that failed there fails the pipeline here too; a launcher
    // that never came or fell silent (longer than host_timeout: a link cut shorter goes unnoticed).
    for (StageRun& r : runs) {
      if (!r.remote || outcome.exit_code) continue;
      const bool failed = (r.state == RunState::Exited && *r.code != 0) || r.state == RunState::Skipped;
      if (!failed || r.failure_seen) continue;
      if (r.stage->required) {
        outcome = {1, "failed",
                   "stage '" + r.stage->name + "' on host " + r.stage->host + " " +
                       (r.state == RunState::Skipped ? "did not start (" + r.note + ")"
                                                     : (r.stopped_by_launcher ? "was stopped (" : "failed (") +
                                                           runtime::describe_exit(*r.code) + ")") +
                       "; its log is on " + r.stage->host + " under its launcher's run folder, logs/" +
                       file_name(r.stage->name) + ".err",
                   r.stage->name};
      } else {
        std::cerr << "hipode-launch: optional stage " << r.stage->name << " on host " << r.stage->host
                  << " failed; going on" << std::endl;
        r.failure_seen = true;
      }
    }
    for (auto& [name, seen] : hosts_seen) {
      if (outcome.exit_code || seen.final) continue;
      bool unfinished = name == p.discovery_host;
      for (const StageRun& r : runs)
        unfinished |= r.remote && r.stage->host == name && r.state != RunState::Exited && r.state != RunState::Skipped;
      if (!unfinished) continue;
      const double silent = seconds_since(seen.seen ? seen.last : start);
      if (silent > p.host_timeout_s) {
        const launch::Host* h = p.find_host(name);
        outcome = {1, "failed",
                   seen.seen ? "host " + name + "'s launcher has been silent for " + fmt_number(std::round(silent)) +
                                   " s (host_timeout " + fmt_number(p.host_timeout_s) + " s): it died, or the network to " +
                                   h->address + " is down"
                             : "host " + name + "'s launcher did not appear on the bus within host_timeout (" +
                                   fmt_number(p.host_timeout_s) + " s): start `hipode-launch " + pipeline_path +
                                   " --host " + name + "` on " + h->address +
                                   " (same description, domain and network), or check that this host reaches it",
                   ""};
      }
    }
    if (discovery && !outcome.exit_code)
      if (const auto code = discovery->poll())
        outcome = {1, "failed",
                   "the discovery server exited (" + runtime::describe_exit(*code) + "); the tail of " +
                       discovery->err_path() + ":\n" + discovery->stderr_tail(15),
                   ""};
    if (outcome.exit_code) break;
    // Starts.
    for (StageRun& r : runs) {
      if (r.remote || r.state != RunState::Waiting) continue;
      bool startable = true;
      std::string blocked, waiting;
      for (const launch::Dependency& d : r.stage->after) {
        const StageRun& dep = runs[by_name[d.stage]];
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
          outcome.exit_code = 1;
          outcome.result = "failed";
          outcome.failed_stage = r.stage->name;
          outcome.message = "stage '" + r.stage->name + "' cannot start: '" + blocked + "', which it waits for, failed";
        }
        continue;
      }
      if (Clock::now() < r.not_before) continue;  // a restart's backoff
      r.note = waiting.empty() ? "" : "for " + waiting;
      if (!startable) continue;
      const std::string base = logs + "/" + file_name(r.stage->name);
      fs::create_directories(fs::path(base).parent_path(), ec);
      try {
        const std::vector<std::string> command = r.stage->command(bin_dir, p);
        std::vector<std::string> environment = r.stage->environment;
        // A stream writer that fails says it will be back, so its readers wait for its next incarnation.
        if (r.stage->restart.on_failure)
          environment.push_back("HIPODE_RESTARTS_LEFT=" + std::to_string(r.stage->restart.tries - r.restarts));
        r.child = std::make_unique<runtime::ChildProcess>(
            command[0], std::vector<std::string>(command.begin() + 1, command.end()), base + ".out", base + ".err",
            r.stage->name, runtime::ChildOptions{.own_process_group = true, .environment = environment, .stop_with_parent = true});
      } catch (const std::exception& e) {
        r.state = RunState::Skipped;
        r.note = e.what();
        if (r.stage->required) {
          outcome = {1, "failed", "stage '" + r.stage->name + "' cannot start: " + e.what(), r.stage->name};
        }
        continue;
      }
      r.state = RunState::Running;
      r.started = Clock::now();
      r.note.clear();
      std::cerr << "hipode-launch: started " << r.stage->name << " (pid " << r.child->pid() << ", " << r.stage->vendor
                << ")" << std::endl;
    }
    if (outcome.exit_code) break;
    bool all_finished = true;
    for (const StageRun& r : runs) all_finished &= r.state == RunState::Exited || r.state == RunState::Skipped;
    launcher_state = "running";
    publish_proxies(false, msg::ComponentState::Running);
    if (all_finished) break;
    if (p.progress_every_s > 0 && Clock::now() >= next_progress) {
      std::cerr << "\n== " << p.name << " at " << fmt_number(std::round(seconds_since(start))) << " s ==\n"
                << progress_table(runs, others, hosts_seen).text() << std::flush;
      next_progress += std::chrono::milliseconds(int64_t(p.progress_every_s * 1000));
      if (next_progress < Clock::now()) next_progress = Clock::now() + std::chrono::milliseconds(int64_t(p.progress_every_s * 1000));
    }
    std::this_thread::sleep_for(50ms);
  }

  const bool stopping = outcome.exit_code != 0;
  if (stopping) {
    std::cerr << "hipode-launch: " << outcome.message << std::endl;
    stop_all(runs, p.grace_s);
  }
  for (StageRun& r : runs)
    if (r.state == RunState::Waiting) {
      r.state = RunState::Skipped;
      r.note = outcome.result;
    }
  take_bus();
  // The last word to the other hosts (acknowledged before the participant goes), and the discovery
  // server kept until the other launchers have ended: they still discover through it.
  if (proxy_writer) {
    // A host not seen yet (this launcher failed early) still has until host_timeout to come and
    // hear why: wait for it before the last word.
    const auto until = start + std::chrono::milliseconds(int64_t(p.host_timeout_s * 1000));
    launcher_state = outcome.result;
    for (;;) {
      bool unseen = false;
      for (const auto& [name, seen] : hosts_seen) unseen |= !seen.seen;
      if (!unseen || Clock::now() > until || g_signal_count.load() >= 2) break;
      publish_proxies(false, msg::ComponentState::Running);
      take_bus();
      std::this_thread::sleep_for(100ms);
    }
    publish_proxies(true, outcome.exit_code == 0 ? msg::ComponentState::Done : msg::ComponentState::Failed);
    proxy_writer.wait_for_acknowledgments(5s);
  }
  if (discovery) {
    const auto deadline = Clock::now() + std::chrono::milliseconds(int64_t(p.host_timeout_s * 1000));
    for (;;) {
      take_bus();
      bool left = false;
      for (const auto& [name, seen] : hosts_seen)
        left |= !seen.final && seen.seen && seconds_since(seen.last) < p.host_timeout_s;
      if (!left || Clock::now() > deadline || g_signal_count.load() >= 2) break;
      std::this_thread::sleep_for(100ms);
    }
    ::kill(-discovery->pid(), SIGTERM);
    if (!discovery->wait(std::chrono::milliseconds(int64_t(p.grace_s * 1000)))) ::kill(-discovery->pid(), SIGKILL);
    discovery->wait(5s);
  }
  proxy_writer = {};
  liveness_writer = {};
  proxy_reader = {};
  liveness_reader = {};
  // Endpoints before their participant (Fast DDS crashes otherwise).
  status_reader = {};
  report_reader = {};
  participant.reset();

  // Results.
  for (StageRun& r : runs)
    if (r.child) r.result = parse_result(*r.child);
  std::vector<std::string> plots;
  for (auto it = fs::recursive_directory_iterator(run_dir, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
    if (it->is_regular_file() && it->path().extension() == ".png") plots.push_back(it->path().string());
  std::sort(plots.begin(), plots.end());

  json summary{{"pipeline", p.name},
               {"host", host.empty() ? json(nullptr) : json(host)},
               {"network", p.network},
               {"description", pipeline_path},
               {"run_dir", run_dir},
               {"domain", p.domain},
               {"result", outcome.result},
               {"exit_code", outcome.exit_code},
               {"message", outcome.message},
               {"failed_stage", outcome.failed_stage},
               {"seconds", seconds_since(start)},
               {"plots", plots},
               {"stages", json::array()}};
  for (const StageRun& r : runs) {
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
           {"command", r.stage->command(bin_dir, p)},
           {"stdout", logs + "/" + file_name(r.stage->name) + ".out"},
           {"stderr", logs + "/" + file_name(r.stage->name) + ".err"},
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
    std::ofstream out(run_dir + "/summary.json");
    out << summary.dump(2) << "\n";
  }
  const Table table = summary_table(runs);
  {
    std::ofstream md(run_dir + "/summary.md");
    md << "# " << p.name << ": " << outcome.result << "\n\n"
       << "Run folder `" << run_dir << "`, description `" << pipeline_path << "`, domain " << p.domain << ", "
       << fmt_number(std::round(seconds_since(start) * 10) / 10) << " s.\n\n";
    if (!outcome.message.empty()) md << "```\n" << outcome.message << "\n```\n\n";
    md << table.markdown() << "\n";
    if (!plots.empty()) {
      md << "Plots:\n\n";
      for (const std::string& f : plots) md << "- `" << f << "`\n";
    }
  }
  std::cout << "\n== " << p.name << ": " << outcome.result << " after "
            << fmt_number(std::round(seconds_since(start) * 10) / 10) << " s ==\n"
            << table.text() << "results: " << run_dir << "/summary.json, " << run_dir << "/summary.md; logs: " << logs
            << "/<stage>.{out,err}\n";
  if (plots.empty()) std::cout << "plots: none (*.png under " << run_dir << ")\n";
  else std::cout << "plots: " << plots.size() << " files (*.png) under " << run_dir << ", e.g. " << plots.front() << "\n";
  std::cout << std::flush;
  if (stopping)  // the reason again, last, so it is what a terminal or CI log ends with
    std::cerr << "hipode-launch: " << outcome.result << ": " << outcome.message.substr(0, outcome.message.find('\n'))
              << " (logs: " << logs << ")" << std::endl;
  return outcome.exit_code;
}
