#include "runner.hpp"

#include <fcntl.h>
#include <gnu/libc-version.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <unistd.h>
#include <xxhash.h>

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

#include "runtime/build_info.hpp"
#include "stats/statistics.hpp"
#include "runtime/child_process.hpp"
#include "runtime/process_setup.hpp"

namespace hipode::experiment {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

namespace {

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::string now_utc() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

// A git command's output, trailing blanks removed; nullopt if it failed.
std::optional<std::string> git_output(const std::string& command) {
  std::string out;
  FILE* p = popen((command + " 2>/dev/null").c_str(), "r");
  if (!p) return std::nullopt;
  char buffer[256];
  while (fgets(buffer, sizeof buffer, p)) out += buffer;
  if (pclose(p) != 0) return std::nullopt;
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

// The tracked files that differ from the commit checked out, one per line (`git status` short form),
// but for those under `results_root` (every experiment's records and reports: what runners and
// `report` write is no code, and a report rebuilt and not yet committed made a runner's records say
// -dirty), when that folder lies inside the work tree and is not all of it.
std::string checkout_changes(const fs::path& results_root) {
  const std::string command = "git status --porcelain --untracked-files=no";
  if (const auto top = git_output("git rev-parse --show-toplevel")) {
    const fs::path root = fs::weakly_canonical(fs::absolute(results_root));
    const fs::path inside = root.lexically_relative(fs::weakly_canonical(*top));
    if (!inside.empty() && inside != "." && *inside.begin() != ".." && root.string().find('\'') == std::string::npos) {
      // A failed git (an unusual path) must not pass for a clean checkout: then without the exclusion.
      if (const auto changes = git_output(command + " -- ':/' ':(exclude)" + root.string() + "'")) return *changes;
    }
  }
  return git_output(command).value_or("");
}

}  // namespace

// What made a record, beyond the commit: the CPU, the instruction set the build was compiled for
// (CMakeLists.txt, HIPODE_ISA), its arithmetic (runtime/build_info.hpp: the same for every build of
// at least AVX2 + FMA), the compiler and the C library (its libm picks its exp/log by CPU).
// Another arithmetic computes other floats, and every file and score downstream differs.
nlohmann::json machine_description() {
  std::string cpu = "?";
  std::ifstream info("/proc/cpuinfo");
  for (std::string line; std::getline(info, line);)
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  return {{"cpu", cpu},
          {"build_isa", runtime::build_isa()},
          {"arithmetic", runtime::arithmetic()},
          {"compiler", runtime::compiler_version()},
          {"libc", gnu_get_libc_version()}};
}

namespace {

// The part of a machine description that decides the floats: all of it but the CPU (another CPU
// computes the same with the same build; the data files' digests show whether it does) and the
// instruction set when an arithmetic is named (x86-64-v3 and -v4 builds compute the same). A
// record without one was made before the arithmetic was defined: its instruction set stays, so it
// matches no build of today.
nlohmann::json build_of(nlohmann::json machine) {
  machine.erase("cpu");
  if (machine.contains("arithmetic")) machine.erase("build_isa");
  return machine;
}

std::string last_line(const fs::path& path) {
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

// The learner's own rate in its latest progress line ("step 164131/200000 (158 steps/s), ..."),
// from the end of its log; nullopt before the first.
std::optional<double> latest_steps_per_s(const fs::path& log) {
  std::ifstream in(log, std::ios::binary | std::ios::ate);
  if (!in) return std::nullopt;
  const std::streamoff size = in.tellg();
  const std::streamoff from = std::max<std::streamoff>(0, size - 8192);
  in.seekg(from);
  std::string tail(static_cast<std::size_t>(size - from), '\0');
  in.read(tail.data(), static_cast<std::streamsize>(tail.size()));
  const std::size_t unit = tail.rfind(" steps/s)");
  if (unit == std::string::npos) return std::nullopt;
  const std::size_t open = tail.rfind('(', unit);
  if (open == std::string::npos) return std::nullopt;
  const double rate = std::strtod(tail.c_str() + open + 1, nullptr);
  return rate > 0 ? std::optional<double>(rate) : std::nullopt;
}

std::string tail_of(const fs::path& path, std::size_t lines) {
  std::ifstream in(path);
  std::vector<std::string> all;
  std::string line;
  while (std::getline(in, line)) all.push_back(line);
  std::string out;
  for (std::size_t i = all.size() > lines ? all.size() - lines : 0; i < all.size(); ++i) out += "    " + all[i] + "\n";
  return out;
}

bool satisfied(const Job& job) {
  return fs::exists(job.record) && (job.kind == JobKind::kLearn || fs::exists(job.data_file));
}

bool selected(const Job& job, const RunOptions& options) {
  if (options.skip_more_seeds && job.more_seed) return false;
  if (options.only.empty()) return true;
  for (const auto& prefix : options.only)
    if (job.id.rfind(prefix, 0) == 0) return true;
  return false;
}

// The record of a finished job, from its outputs.
// `commit`: the runner's checkout; `built_from`: programs_built_from(the jobs);
// `cpu`: the job's CPU seconds over all its starts (cpu_with).
nlohmann::json make_record(const Experiment& e, const Job& job, const std::string& commit,
                           const nlohmann::json& built_from, double wall_seconds, const nlohmann::json& cpu) {
  nlohmann::json r{{"experiment", e.name}, {"kind", to_string(job.kind)}, {"id", job.id},   {"dataset", job.dataset},
                   {"commit", commit},     {"finished", now_utc()},       {"wall_seconds", wall_seconds},
                   {"cpu_seconds", cpu.value("cpu_seconds", 0.0)}, {"machine", machine_description()}};
  r["built_from"] = nlohmann::json::object();
  for (const auto& c : job.commands)
    if (!c.argv.empty()) {
      const std::string name = fs::path(c.argv[0]).filename().string();
      r["built_from"][name] = built_from.value(name, "unknown");
    }
  if (cpu.value("unmeasured_starts", false)) r["cpu_seconds_partial"] = true;  // at least this much
  switch (job.kind) {
    case JobKind::kDataset: {
      r["file"] = job.data_file.string();
      r["file_bytes"] = fs::file_size(job.data_file);
      r["file_xxh3"] = fmt::format("{:016x}", file_digest(job.data_file));
      r["fidelity"] = read_json(job.commands[1].stdout_path);
      break;
    }
    case JobKind::kAugment: {
      r["condition"] = job.condition;
      r["augment_seed"] = job.seed;
      r["command"] = job.commands[0].argv;
      r["file"] = job.data_file.string();
      r["file_bytes"] = fs::file_size(job.data_file);
      r["file_xxh3"] = fmt::format("{:016x}", file_digest(job.data_file));
      const std::string summary = last_line(job.commands[0].stdout_path);
      const auto diagnostics = nlohmann::json::parse(summary, nullptr, false);
      if (diagnostics.is_discarded())
        throw ExperimentError(job.commands[0].stdout_path.string() + ": the last line is not hipode-augment's JSON");
      r["augment"] = diagnostics;  // hipode-augment --json: acceptance, value lift, held-out errors, seconds
      // Its learners take their synthetic_amount per real transition and refuse a file with fewer:
      // said once, here, rather than by each of them.
      const std::uint64_t made = diagnostics.value("synthetic", std::uint64_t(0)),
                          real = diagnostics.value("real_received", std::uint64_t(0));
      const double amount = e.synthetic_amount_taken_from(job.condition);
      const auto needed = std::uint64_t(std::llround(amount * double(real)));
      if (made < needed)
        throw ExperimentError(fmt::format(
            "{} holds {} synthetic transitions and its learners take {} (synthetic_amount {} of {} real "
            "ones); its run folder {} says why (diagnostics.json: states, accepted, rejected)",
            job.data_file.string(), made, needed, amount, real, job.run_dir.string()));
      r["fidelity"] = read_json(job.commands[1].stdout_path);
      break;
    }
    case JobKind::kLearn: {
      r["learner"] = job.learner;
      r["algo"] = job.algo;
      r["condition"] = job.condition;
      r["seed"] = job.seed;
      if (e.condition(job.condition).augmented) r["augment_seed"] = job.augment_seed;
      r["command"] = job.commands[0].argv;
      const std::string summary = last_line(job.commands[0].stdout_path);
      const auto learn = nlohmann::json::parse(summary, nullptr, false);
      if (learn.is_discarded() || !learn.contains("evaluations"))
        throw ExperimentError(job.commands[0].stdout_path.string() + ": the last line is not hipode-learn's JSON");
      r["steps"] = learn["steps"];
      r["real_transitions"] = learn["real_received"];
      r["synthetic_transitions"] = learn["synthetic_received"];
      r["train_seconds"] = learn["train_seconds"];
      r["eval_seconds"] = learn["eval_seconds"];
      r["resumed_from"] = learn["resumed_from"];
      r["evaluations"] = learn["evaluations"];
      r["summary"] = summarize_evaluations(learn["evaluations"]);
      break;
    }
  }
  return r;
}

struct Running {
  const Job* job;
  std::size_t command = 0;
  std::unique_ptr<runtime::ChildProcess> child;
  Clock::time_point started;
  std::string started_utc;
  double cpu_seconds = 0;  // of this start's ended commands
};

// The CPU seconds of a job's earlier starts (each start that ends adds its own), kept in its run
// folder as {"cpu_seconds": s, "start_open": true while a start runs, "unmeasured_starts": true if
// a start predates this accounting or never said how it ended (its runner killed outright)}, so
// the record of a resumed job counts its compute whole; its wall time cannot (pauses, waits for a
// CPU that other work held).
fs::path cpu_seconds_file(const Job& j) { return j.run_dir / "cpu-seconds.json"; }
nlohmann::json earlier_cpu(const Job& j) {
  return fs::exists(cpu_seconds_file(j)) ? read_json(cpu_seconds_file(j)) : nlohmann::json{{"cpu_seconds", 0.0}};
}
nlohmann::json cpu_with(const Job& j, double seconds) {
  nlohmann::json cpu = earlier_cpu(j);
  cpu["cpu_seconds"] = cpu.value("cpu_seconds", 0.0) + seconds;
  cpu.erase("start_open");
  return cpu;
}
// At a job's start: an earlier start left logs but no CPU file (it predates the accounting), or
// left its start open (it never ended in a runner's hands): its CPU time is unknown.
void open_cpu_start(const Job& j) {
  nlohmann::json cpu = earlier_cpu(j);
  const bool unmeasured = fs::exists(cpu_seconds_file(j)) ? cpu.value("start_open", false)
                                                           : fs::exists(j.commands[0].stderr_path);
  if (unmeasured) cpu["unmeasured_starts"] = true;
  cpu["start_open"] = true;
  write_json_atomically(cpu_seconds_file(j), cpu);
}

class RunnerLock {
 public:
  explicit RunnerLock(const fs::path& path) {
    fd_ = ::open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
    if (fd_ < 0) throw ExperimentError("cannot open " + path.string());
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw ExperimentError("another runner holds " + path.string() +
                            " (hipode-experiment status names it; pause, resume or stop it there)");
    }
  }
  ~RunnerLock() { ::close(fd_); }

 private:
  int fd_ = -1;
};

bool process_alive(int pid) { return pid > 0 && (::kill(pid, 0) == 0 || errno == EPERM); }

std::string process_cmdline(int pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/cmdline");
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (auto& c : s)
    if (c == '\0') c = ' ';
  return s;
}

}  // namespace

nlohmann::json read_json(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw ExperimentError("cannot read " + path.string());
  const auto j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded()) throw ExperimentError(path.string() + ": not valid JSON");
  return j;
}

void write_json_atomically(const fs::path& path, const nlohmann::json& j) {
  fs::create_directories(path.parent_path());
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    out << j.dump(1) << "\n";
    if (!out) throw ExperimentError("cannot write " + tmp.string());
  }
  fs::rename(tmp, path);
}

std::uint64_t file_digest(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ExperimentError("cannot read " + path.string());
  XXH3_state_t* state = XXH3_createState();
  XXH3_64bits_reset(state);
  std::vector<char> buffer(1 << 20);
  while (in) {
    in.read(buffer.data(), std::streamsize(buffer.size()));
    XXH3_64bits_update(state, buffer.data(), std::size_t(in.gcount()));
  }
  const std::uint64_t digest = XXH3_64bits_digest(state);
  XXH3_freeState(state);
  return digest;
}

nlohmann::json summarize_evaluations(const nlohmann::json& evaluations, std::size_t k) {
  if (!evaluations.is_array() || evaluations.empty()) throw ExperimentError("a run without evaluations");
  const std::size_t n = evaluations.size(), from = n > k ? n - k : 0;
  double last_k = 0, best = -1e300;
  std::int64_t best_step = 0;
  for (std::size_t i = from; i < n; ++i) last_k += evaluations[i]["score"].get<double>() / double(n - from);
  for (const auto& e : evaluations)
    if (e["score"].get<double>() > best) {
      best = e["score"].get<double>();
      best_step = e["step"].get<std::int64_t>();
    }
  return {{"last", evaluations.back()["score"]},
          {"last_step", evaluations.back()["step"]},
          {"last_k_mean", last_k},
          {"k", n - from},
          {"best", best},
          {"best_step", best_step}};
}

// A job's run folder names the build that started it: a checkpoint of another build resumed here
// would give a run that is neither build's result.
void claim_run_dir(const Job& j) {
  if (j.run_dir.empty()) return;
  const fs::path mark = j.run_dir / "build.json";
  const nlohmann::json here = build_of(machine_description());
  if (fs::exists(mark)) {
    const nlohmann::json started_by = read_json(mark);
    if (started_by != here)
      throw ExperimentError(fmt::format("{} was started by another build ({}; this one: {}): its checkpoints cannot "
                                        "be resumed here. Remove the folder to run the job again from the start",
                                        j.run_dir.string(), started_by.dump(), here.dump()));
    return;
  }
  fs::create_directories(j.run_dir);
  write_json_atomically(mark, here);
}

namespace {

// The programs of `from` that `planned` runs, copied to `into` (replacing an earlier copy), and
// `planned` with those commands pointing at the copies.
std::vector<Job> run_from_a_copy(const std::vector<Job>& planned, const fs::path& from, const fs::path& into) {
  const fs::path source = fs::canonical(from);
  if (fs::exists(into) && fs::equivalent(source, into)) return planned;
  std::set<std::string> programs;
  for (const auto& j : planned)
    for (const auto& c : j.commands)
      if (!c.argv.empty() && fs::path(c.argv[0]).parent_path() == source)
        programs.insert(fs::path(c.argv[0]).filename().string());
  const fs::path fresh = into.string() + ".new";
  fs::remove_all(fresh);
  fs::create_directories(fresh);
  for (const auto& program : programs) fs::copy_file(source / program, fresh / program);
  fs::remove_all(into);
  fs::rename(fresh, into);
  std::vector<Job> jobs = planned;
  for (auto& j : jobs)
    for (auto& c : j.commands)
      if (!c.argv.empty() && fs::path(c.argv[0]).parent_path() == source)
        c.argv[0] = (into / fs::path(c.argv[0]).filename()).string();
  return jobs;
}

}  // namespace

nlohmann::json programs_built_from(const std::vector<Job>& jobs) {
  nlohmann::json built_from = nlohmann::json::object();
  for (const auto& j : jobs)
    for (const auto& c : j.commands) {
      if (c.argv.empty()) continue;
      const std::string name = fs::path(c.argv[0]).filename().string();
      if (built_from.contains(name)) continue;
      std::string out;
      // Without the runner's own parent's pid (runtime/process_setup.hpp): the shell between would
      // make the program take its parent for dead and stop before it answered.
      const std::string query =
          std::string("env -u ") + runtime::kStopWithParentVariable + " '" + c.argv[0] + "' --version 2>/dev/null";
      if (FILE* p = popen(query.c_str(), "r")) {
        char buffer[512];
        while (fgets(buffer, sizeof buffer, p)) out += buffer;
        if (pclose(p) != 0) out.clear();
      }
      const std::string marker = name + " commit ";
      std::string commit = "unknown";
      if (out.rfind(marker, 0) == 0) commit = out.substr(marker.size(), out.find_first_of(", \n", marker.size()) - marker.size());
      built_from[name] = commit;
    }
  return built_from;
}

std::set<std::string> jobs_to_do(const std::vector<Job>& jobs, const RunOptions& options) {
  std::map<std::string, const Job*> by_id;
  for (const auto& j : jobs) by_id[j.id] = &j;
  std::set<std::string> required;
  std::vector<const Job*> stack;
  for (const auto& j : jobs)
    if (selected(j, options) && !fs::exists(j.record)) stack.push_back(&j);
  while (!stack.empty()) {
    const Job* j = stack.back();
    stack.pop_back();
    if (!required.insert(j->id).second) continue;
    for (const auto& n : j->needs) {
      const auto it = by_id.find(n);
      if (it == by_id.end()) throw ExperimentError("job " + j->id + " needs " + n + ", which the plan lacks");
      if (!satisfied(*it->second)) stack.push_back(it->second);
    }
  }
  return required;
}

int run_plan(const Experiment& e, const std::vector<Job>& planned, const RunOptions& options) {
  fs::create_directories(e.work_dir);
  const RunnerLock lock(e.work_dir / "runner.lock");
  const std::vector<Job> jobs =
      options.binaries_from.empty() ? planned : run_from_a_copy(planned, options.binaries_from, e.work_dir / "bin");
  const fs::path state_path = e.work_dir / "runner.json";
  if (fs::exists(state_path)) {
    // A runner that was killed (SIGKILL) leaves its jobs running: never start them twice.
    const auto previous = nlohmann::json::parse(std::ifstream(state_path), nullptr, false);
    if (!previous.is_discarded() && previous.contains("running"))
      for (const auto& r : previous["running"]) {
        const int pid = r.value("pid", 0);
        if (process_alive(pid) && process_cmdline(pid).find(r.value("run_dir", "?")) != std::string::npos)
          throw ExperimentError(fmt::format("job {} of an earlier runner still runs as pid {}; wait for it or kill it",
                                            r.value("id", "?"), pid));
      }
  }
  if (options.nice > getpriority(PRIO_PROCESS, 0)) setpriority(PRIO_PROCESS, 0, options.nice);
  fs::remove(e.work_dir / "paused");
  // The commit checked out where the runner runs (whose description it reads), "-dirty" if the work
  // tree differs outside the results ("unknown" outside git). Not necessarily the one its binaries
  // were built from.
  const std::string head = git_output("git rev-parse HEAD").value_or("");
  const std::string changes = head.empty() ? std::string() : checkout_changes(e.results_dir.parent_path());
  const std::string commit = head.empty() ? "unknown" : changes.empty() ? head : head + "-dirty";
  // Said at once, since every record this runner writes carries it: stop, commit, and run again,
  // and no record says -dirty.
  if (!changes.empty())
    spdlog::warn("the checkout differs from its commit, so this runner's records will say {}:\n{}", commit, changes);
  // A data file already at hand must be the one its record describes: jobs that read it would
  // otherwise mix results of two different files (made on another machine, or by other code).
  for (const auto& j : jobs) {
    if (j.kind == JobKind::kLearn || !fs::exists(j.record) || !fs::exists(j.data_file)) continue;
    const auto record = read_json(j.record);
    const std::string want = record.value("file_xxh3", ""), have = fmt::format("{:016x}", file_digest(j.data_file));
    if (want != have)
      throw ExperimentError(fmt::format(
          "{} is not the file its record {} describes (xxh3 {} here, {} in the record, made at commit {} on {}; this "
          "machine: {}): results made from the two cannot be mixed. Start a new results folder, or bring back that "
          "file",
          j.data_file.string(), j.record.string(), have, want, record.value("commit", "?"),
          record.contains("machine") ? record["machine"].dump() : std::string("an unrecorded machine"),
          machine_description().dump()));
  }
  // Records of one results folder come from one build: a score made by another instruction set,
  // compiler or C library cannot be checked here (only data files carry a digest) and would be averaged silently.
  // Another CPU is allowed: the data-file digests above show whether it computes the same.
  const nlohmann::json here = build_of(machine_description());
  for (const auto& j : jobs) {
    if (!fs::exists(j.record)) continue;
    const auto record = read_json(j.record);
    const nlohmann::json made_by = build_of(record.value("machine", nlohmann::json::object()));
    if (made_by != here)
      throw ExperimentError(fmt::format(
          "{} was made by another build ({}) than this one ({}): results of two builds cannot be mixed. Start a new "
          "results folder, or run with that build",
          j.record.string(), made_by.empty() ? std::string("unrecorded") : made_by.dump(), here.dump()));
  }
  const std::set<std::string> required = jobs_to_do(jobs, options);
  std::map<std::string, const Job*> by_id;
  for (const auto& j : jobs) by_id[j.id] = &j;

  std::set<std::string> finished, failed;
  std::vector<Running> running;
  const std::size_t total = required.size();
  const nlohmann::json built_from = programs_built_from(jobs);
  spdlog::info("experiment {}: {} jobs to do of {} planned, {} at a time, commit {}, programs built from {}", e.name,
               total, jobs.size(), options.jobs, commit, built_from.dump());
  // A program built from a work tree that differed from its commit is code no commit holds: its
  // records cannot be remade. Said at once, as the checkout is: stop, commit, rebuild, run again.
  std::vector<std::string> built_dirty;
  for (const auto& [name, from] : built_from.items())
    if (from.get<std::string>().ends_with("-dirty")) built_dirty.push_back(name + " (" + from.get<std::string>() + ")");
  if (!built_dirty.empty())
    spdlog::warn("programs built from a work tree that differed from its commit, so this runner's records will say "
                 "so: {}",
                 fmt::join(built_dirty, ", "));

  const std::string runner_started = now_utc();
  auto write_state = [&] {
    nlohmann::json state{{"pid", ::getpid()},   {"started", runner_started},         {"jobs", options.jobs},
                         {"commit", commit}, {"built_from", built_from}, {"machine", machine_description()}};
    state["running"] = nlohmann::json::array();
    for (const auto& r : running)
      state["running"].push_back({{"id", r.job->id},
                                  {"pid", r.child->pid()},
                                  {"run_dir", r.job->run_dir.string()},
                                  {"started", r.started_utc},
                                  {"command", r.command}});
    write_json_atomically(state_path, state);
  };
  auto needs_met = [&](const Job& j) {
    for (const auto& n : j.needs) {
      if (failed.count(n)) return false;
      if (finished.count(n)) continue;
      // A need this run makes (again) is met once it finished, checked against its record, not
      // when its file appears: a learner once started on a synthetic file still being remade.
      if (required.count(n) || !satisfied(*by_id.at(n))) return false;
    }
    return true;
  };
  auto blocked = [&](const Job& j) {
    for (const auto& n : j.needs)
      if (failed.count(n)) return true;
    return false;
  };
  auto start_command = [&](Running& r) {
    const Command& c = r.job->commands[r.command];
    fs::create_directories(c.stdout_path.parent_path());
    // A resumed job's earlier logs stay beside the new ones (<log>.1, .2, ...), as the launcher keeps
    // a restarted stage's: they say how far it got and why it stopped.
    for (const fs::path& log : {c.stdout_path, c.stderr_path}) {
      if (!fs::exists(log)) continue;
      int n = 1;
      while (fs::exists(log.string() + "." + std::to_string(n))) ++n;
      fs::rename(log, log.string() + "." + std::to_string(n));
    }
    if (!r.job->data_file.empty() && r.job->data_file.has_parent_path())
      fs::create_directories(r.job->data_file.parent_path());
    runtime::ChildOptions child_options;
    child_options.own_process_group = true;  // Ctrl-C reaches the runner, which stops its jobs in order
    child_options.stop_with_parent = true;   // a runner killed outright leaves no job running
    r.child = std::make_unique<runtime::ChildProcess>(
        c.argv[0], std::vector<std::string>(c.argv.begin() + 1, c.argv.end()), c.stdout_path.string(),
        c.stderr_path.string(), r.job->id, child_options);
  };
  auto finish = [&](Running& r) {
    const Job& j = *r.job;
    try {
      const nlohmann::json record = make_record(e, j, commit, built_from, seconds_since(r.started), cpu_with(j, r.cpu_seconds));
      if (fs::exists(j.record)) {
        // Remade on demand (a new machine): it must be the file the record describes.
        const auto old = read_json(j.record);
        if (old.value("file_xxh3", "") != record.value("file_xxh3", "")) {
          // Set aside, so no later run takes it for the file of the record.
          const fs::path aside = j.data_file.string() + ".differs";
          fs::rename(j.data_file, aside);
          throw ExperimentError(fmt::format("{} was made again and differs from its record {} (xxh3 {} vs {}; record "
                                            "made at commit {} on {}, this machine {}): the same command no longer "
                                            "makes the same file; it is kept as {}",
                                            j.data_file.string(), j.record.string(), record.value("file_xxh3", ""),
                                            old.value("file_xxh3", ""), old.value("commit", "?"),
                                            old.contains("machine") ? old["machine"].dump() : std::string("?"),
                                            machine_description().dump(), aside.string()));
        }
      } else {
        write_json_atomically(j.record, record);
      }
      finished.insert(j.id);
      spdlog::info("[{}/{}] done {} ({:.0f} s){}", finished.size() + failed.size(), total, j.id,
                   seconds_since(r.started),
                   j.kind == JobKind::kLearn
                       ? fmt::format(": last {:.1f}, last-5 mean {:.1f}, best {:.1f}", record["summary"]["last"].get<double>(),
                                     record["summary"]["last_k_mean"].get<double>(), record["summary"]["best"].get<double>())
                       : "");
    } catch (const std::exception& ex) {
      failed.insert(j.id);
      spdlog::error("job {} failed: {}", j.id, ex.what());
    }
  };

  auto last_progress = Clock::now();
  bool stopping = false;
  for (;;) {
    if (options.stop && options.stop->load() && !stopping) {
      stopping = true;
      spdlog::warn("stopping: SIGTERM to {} running jobs (they checkpoint; `run` again resumes them)", running.size());
      for (auto& r : running) r.child->kill(SIGTERM);
    }
    // Start what is ready, in plan order.
    if (!stopping)
      for (const auto& j : jobs) {
        if (int(running.size()) >= options.jobs) break;
        if (!required.count(j.id) || finished.count(j.id) || failed.count(j.id)) continue;
        bool already = false;
        for (const auto& r : running) already |= r.job == &j;
        if (already) continue;
        if (blocked(j)) {
          failed.insert(j.id);
          spdlog::error("job {} skipped: a job it needs failed", j.id);
          continue;
        }
        if (!needs_met(j)) continue;
        Running r{&j, 0, nullptr, Clock::now(), now_utc()};
        try {
          claim_run_dir(j);
          open_cpu_start(j);
          start_command(r);
        } catch (const std::exception& ex) {
          failed.insert(j.id);
          spdlog::error("job {} failed to start: {}", j.id, ex.what());
          continue;
        }
        spdlog::info("start {}", j.id);
        running.push_back(std::move(r));
        write_state();
      }
    if (running.empty()) break;
    std::this_thread::sleep_for(200ms);
    for (std::size_t i = 0; i < running.size();) {
      Running& r = running[i];
      const auto code = r.child->poll();
      if (!code) {
        ++i;
        continue;
      }
      const Command& c = r.job->commands[r.command];
      r.cpu_seconds += r.child->cpu_seconds().value_or(0.0);
      if (*code != 0) {
        // Stopped or failed: what this start used is kept for the start that resumes it.
        try {
          write_json_atomically(cpu_seconds_file(*r.job), cpu_with(*r.job, r.cpu_seconds));
        } catch (const std::exception& ex) {
          spdlog::warn("{}: {}", r.job->id, ex.what());
        }
        if (!stopping) {
          failed.insert(r.job->id);
          spdlog::error("job {} failed: {} exited with {}; {}\n{}", r.job->id, fs::path(c.argv[0]).filename().string(),
                        runtime::describe_exit(*code), c.stderr_path.string(), tail_of(c.stderr_path, 8));
        }
      } else if (++r.command < r.job->commands.size()) {
        try {
          start_command(r);
          write_state();
          ++i;
          continue;
        } catch (const std::exception& ex) {
          failed.insert(r.job->id);
          spdlog::error("job {} failed: {}", r.job->id, ex.what());
        }
      } else {
        finish(r);
      }
      running.erase(running.begin() + std::ptrdiff_t(i));
      write_state();
    }
    if (seconds_since(last_progress) >= options.progress_seconds) {
      last_progress = Clock::now();
      const Status s = experiment_status(e, jobs);
      spdlog::info("progress: {} done, {} running, {} left, {} failed{}", s.done, s.running, s.left, s.failed,
                   fmt::format(", about {:.1f} h to go{}", s.eta_seconds / 3600,
                               s.eta_guessed ? " (partly guessed: some kinds of job have not finished once)" : ""));
    }
  }
  fs::remove(state_path);
  if (stopping) {
    spdlog::warn("stopped; {} jobs done this time, {} failed", finished.size(), failed.size());
    return int(failed.size());
  }
  spdlog::info("experiment {}: {} jobs done, {} failed", e.name, finished.size(), failed.size());
  return int(failed.size());
}

Status experiment_status(const Experiment& e, const std::vector<Job>& jobs) {
  Status s;
  std::map<std::string, nlohmann::json> running;
  int slots = 1;
  // The machine and build whose runs are timed: the live runner's, else this program's.
  nlohmann::json timed_on = machine_description();
  const fs::path state_path = e.work_dir / "runner.json";
  if (fs::exists(state_path)) {
    const auto state = nlohmann::json::parse(std::ifstream(state_path), nullptr, false);
    if (!state.is_discarded() && process_alive(state.value("pid", 0))) {
      s.runner_pid = state.value("pid", 0);
      if (state.contains("machine")) timed_on = state["machine"];
      slots = std::max(1, state.value("jobs", 1));
      for (const auto& r : state["running"]) running[r.value("id", "")] = r;
    }
  }
  s.paused = s.runner_pid && fs::exists(e.work_dir / "paused");
  // What a job of each kind (and learner algorithm) takes. Records may come from other machines
  // (one slower machine's records once made the ETA six times too long), so first the whole runs
  // recorded on this CPU with this build, their median (a few runs slowed by other work beside
  // the runner do not stretch it); then the rate of that kind's learners running now (their latest
  // progress lines: what the last minute allowed, which a build or a test suite beside it can cut
  // tenfold); then the record of that kind that finished last; then a guess from the budget.
  auto key_of = [](const Job& j) { return std::string(to_string(j.kind)) + "/" + j.algo; };
  struct Measured {
    std::vector<double> this_machine;  // whole-run seconds of the records made on this CPU and build
    std::string last_finished;
    double last_seconds = 0, last_eval_seconds = 0;
  };
  std::map<std::string, Measured> measured;  // by key_of
  for (const auto& j : jobs) {
    if (!fs::exists(j.record)) continue;
    try {
      const auto r = read_json(j.record);
      const double t = j.kind == JobKind::kLearn
                           ? r.value("train_seconds", 0.0) + r.value("eval_seconds", 0.0)
                           : r.value("wall_seconds", 0.0);
      if (t <= 0) continue;
      const std::string finished = r.value("finished", std::string());  // ISO 8601 UTC: sorts as text
      Measured& m = measured[key_of(j)];
      const auto made_on = r.value("machine", nlohmann::json::object());
      if (made_on.value("cpu", "") == timed_on.value("cpu", "?") &&
          made_on.value("build_isa", "") == timed_on.value("build_isa", "?"))
        m.this_machine.push_back(t);
      if (m.last_seconds == 0 || finished >= m.last_finished) {
        m.last_finished = finished;
        m.last_seconds = t;
        m.last_eval_seconds = r.value("eval_seconds", 0.0);
      }
    } catch (const std::exception&) {
    }
  }
  std::map<std::string, std::pair<double, int>> live_rates;  // key -> (sum of steps/s, count)
  for (const auto& j : jobs) {
    if (j.kind != JobKind::kLearn || !running.count(j.id) || fs::exists(j.record)) continue;
    if (const auto rate = latest_steps_per_s(j.run_dir / "learn.err")) {
      live_rates[key_of(j)].first += *rate;
      live_rates[key_of(j)].second += 1;
    }
  }
  double work_left = 0;
  // Until a job of a kind has finished, its time is guessed from the budget and the rates this
  // machine showed (docs/results.md: TD3+BC ~380, IQL ~300, CQL ~11 steps/s; HIPODE ~90 steps/s).
  auto guess = [&](const Job& j) {
    switch (j.kind) {
      case JobKind::kDataset: return 180.0;
      case JobKind::kAugment: return double(e.augment_steps_of(e.condition(j.condition))) / 90 + 60;
      case JobKind::kLearn: {
        const double rate = j.algo == "iql" ? 300 : j.algo == "cql" ? 11 : 380;
        const double evals = double(e.budget.learn_steps / e.budget.eval_every) * e.budget.eval_episodes * 0.2;
        return double(e.budget.learn_steps) / rate + evals;
      }
    }
    return 0.0;
  };
  for (const auto& dataset : e.datasets) s.blocks.push_back({dataset, 0, 0});
  if (e.more_seeds) s.blocks.push_back({"more-seeds", 0, 0});
  // On a new machine a dataset or synthetic file whose record is in, but which a job still to run
  // reads, is made again first: that job is not done (its record alone once showed "0 running"
  // while the runner remade thirteen files).
  const std::set<std::string> to_do = jobs_to_do(jobs, RunOptions{});
  for (const auto& j : jobs) {
    StatusLine line{j.id, "left", ""};
    const std::string block_name = j.more_seed ? "more-seeds" : j.dataset;
    const auto block = std::find_if(s.blocks.begin(), s.blocks.end(),
                                    [&](const BlockStatus& b) { return b.name == block_name; });
    if (block != s.blocks.end()) ++block->total;
    const bool recorded = fs::exists(j.record), remake = recorded && to_do.count(j.id);
    if (remake) line.detail = "made again: its record is in, its file is not here";
    // A block answers by its records: remaking a file for later runs does not reopen it.
    if (recorded && block != s.blocks.end()) ++block->done;
    if (recorded && !remake) {
      line.state = "done";
      ++s.done;
      if (j.kind == JobKind::kLearn) {
        try {
          const auto r = read_json(j.record);
          line.detail = fmt::format("last {:.1f}, last-5 {:.1f}, best {:.1f}", r["summary"]["last"].get<double>(),
                                    r["summary"]["last_k_mean"].get<double>(), r["summary"]["best"].get<double>());
        } catch (const std::exception& ex) {
          line.detail = ex.what();
        }
      }
    } else {
      double fraction_left = 1;
      if (running.count(j.id)) {
        line.state = "running";
        ++s.running;
        if (j.kind == JobKind::kLearn) {
          // The last evaluation written so far.
          const std::string last = last_line(j.run_dir / "evaluations.csv");
          const auto comma = last.find(',');
          if (comma != std::string::npos && std::isdigit(static_cast<unsigned char>(last[0]))) {
            const double step = std::strtod(last.c_str(), nullptr);
            fraction_left = std::max(0.0, 1 - step / double(e.budget.learn_steps));
            line.detail = fmt::format("step {:.0f}/{}", step, e.budget.learn_steps);
          }
        }
        line.detail += (line.detail.empty() ? "" : ", ") + std::string("since ") + running[j.id].value("started", "?");
      } else {
        ++s.left;
      }
      const auto live = live_rates.find(key_of(j));
      const auto m = measured.find(key_of(j));
      if (m != measured.end() && !m->second.this_machine.empty()) {
        work_left += fraction_left * stats::median(m->second.this_machine);
      } else if (live != live_rates.end()) {
        const double eval = m != measured.end() ? m->second.last_eval_seconds : 0.0;
        work_left += fraction_left * (double(e.budget.learn_steps) * live->second.second / live->second.first + eval);
      } else if (m != measured.end() && m->second.last_seconds > 0) {
        work_left += fraction_left * m->second.last_seconds;
      } else {
        work_left += fraction_left * guess(j);
        s.eta_guessed = true;
      }
    }
    s.lines.push_back(line);
    // The jobs run in plan order, block after block: a block is whole once the work up to its
    // last job is done.
    if (block != s.blocks.end() && block->done < block->total) block->eta_seconds = work_left / slots;
  }
  s.eta_seconds = work_left / slots;
  s.eta_jobs = slots;
  return s;
}

void signal_runner(const Experiment& e, int signal) {
  const fs::path state_path = e.work_dir / "runner.json";
  if (!fs::exists(state_path)) throw ExperimentError("no runner is running experiment " + e.name);
  const auto state = read_json(state_path);
  const int pid = state.value("pid", 0);
  if (!process_alive(pid)) throw ExperimentError("the runner of " + e.name + " (pid " + std::to_string(pid) + ") is gone");
  if (signal == SIGTERM) {
    // The runner passes it on to its jobs (they checkpoint); a paused one must run to do so.
    for (const auto& r : state["running"]) ::kill(-r.value("pid", 0), SIGCONT);
    ::kill(pid, SIGCONT);
    ::kill(pid, SIGTERM);
    fs::remove(e.work_dir / "paused");
    return;
  }
  // The runner stops first and goes on last, so it never sees a job of its own stopped.
  if (signal == SIGSTOP) ::kill(pid, SIGSTOP);
  for (const auto& r : state["running"]) ::kill(-r.value("pid", 0), signal);  // each job is its own group
  if (signal != SIGSTOP) ::kill(pid, signal);
  if (signal == SIGSTOP) std::ofstream(e.work_dir / "paused") << now_utc() << "\n";
  if (signal == SIGCONT) fs::remove(e.work_dir / "paused");
}

}  // namespace hipode::experiment
