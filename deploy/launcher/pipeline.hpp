// A pipeline description (deploy/pipelines/*.yaml, schema in deploy/README.md): the stages
// hipode-launch starts, each its own process, with their arguments after substitution.
#pragma once

#include <yaml-cpp/yaml.h>

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace hipode::launch {

// A description that cannot be used: the message names the key (and stage).
struct PipelineError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// "after" of a stage: start once `stage` printed a line starting with "ready" (or published
// status Running/Done on the bus), or once it exited with code 0 (`done`).
struct Dependency {
  std::string stage;
  bool until_done = false;
};

// What the launcher does when a stage exits non-zero (not stopped by the launcher): `never`
// (the pipeline fails, the default) or `on-failure`: start it again, up to `tries` times, after
// backoff_s, 2 backoff_s, 4 backoff_s, ... (the same command: learners and augmenters resume from
// their checkpoints in the run folder).
struct RestartPolicy {
  bool on_failure = false;
  int tries = 3;
  double backoff_s = 1.0;
};

struct Pipeline;

struct Stage {
  std::string name;   // e.g. produce, augment/shard0, learn/td3bc-real
  std::string role;   // producer | augmenter | consumer | tool
  std::string exe;    // name under the bin dir (or a path with a '/')
  std::string script; // for an interpreter exe (python3): its script, first on the command line
  std::string vendor; // fastdds | cyclone, passed as --dds
  std::vector<std::string> args;  // after substitution
  std::vector<Dependency> after;
  bool required = true;
  RestartPolicy restart;
  bool bus = true;     // false: the executable takes no bus options (--dds, --domain, --network)
  std::vector<std::string> environment;  // "NAME=value" entries added to the stage's environment
  std::string host;    // the host it runs on (a key of Pipeline::hosts); empty without hosts
  // The whole command: program, bus options (vendor, domain, network, security), args.
  std::vector<std::string> command(const std::string& bin_dir, const Pipeline& pipeline) const;
  // Its DDS Security identity: the name with '/' as '.' (as bus::identity_name maps it), and the
  // role its permissions grant (deploy/make-security.sh: a tool reads streams as a consumer does).
  std::string identity() const;
  std::string security_role() const;
  std::string program(const std::string& bin_dir) const;
};

// A machine of the pipeline: `hipode-launch --host NAME` runs there and starts its stages.
struct Host {
  std::string name;
  std::string address;  // IPv4 address (or name) the other hosts reach it at
};

struct Pipeline {
  std::string name = "pipeline";
  uint32_t domain = 0;
  // --network of every stage and the launcher: loopback | any | peers=A,B,... | discovery-server=A:P;
  // empty: the executables' default. `peers` in the description becomes peers=<every host's address>.
  std::string network;
  std::vector<Host> hosts;         // empty: every stage runs where the launcher runs
  std::string discovery_host;      // network {discovery_server: HOST}: its launcher runs `fastdds discovery`
  uint16_t discovery_port = 11811;
  double host_timeout_s = 60;      // a host's launcher unseen or silent this long fails the pipeline
  std::string run_root = "runs";
  std::string status_vendor = "fastdds";  // the launcher's own participant
  double timeout_s = 0;            // 0: none
  double grace_s = 10;             // SIGTERM -> SIGKILL
  double progress_every_s = 5;
  std::string dataset;             // path ("" if none)
  std::vector<std::string> dataset_make;  // command that makes it when missing
  std::string security_dir;        // DDS Security folder ("" if none): every stage gets --security, --identity
  std::vector<std::string> security_make;  // makes missing identities: run with DIR NAME=ROLE... appended
  std::map<std::string, std::string> vars;
  std::vector<Stage> stages;
  std::string run_dir;
  YAML::Node resolved;             // the description after overrides and substitutions

  const Stage* find(const std::string& stage) const;
  const Host* find_host(const std::string& host) const;
  // The discovery server's command (`fastdds discovery -i 0 -l ADDR -p PORT -x PROFILE@FILE`, the
  // profile hipode_discovery_server of qos_dir's fastdds.xml), empty if none.
  std::vector<std::string> discovery_command(const std::string& qos_dir) const;
  // Why this pipeline cannot run secured ("" if it can): its participants (stages and the
  // launcher's own, on status_vendor) must all be of one vendor.
  std::string security_problem() const;
};

// The launcher's own identity in a secured pipeline (role launcher).
inline constexpr const char* kLauncherIdentity = "hipode-launch";

// Reads `path`, applies `overrides` ("key=value", see deploy/README.md) and substitutes
// ${run_dir}, ${dataset}, ${domain}, ${name}, ${bin_dir}, ${stage} and the `vars`.
// `run_dir` may be empty: then <run_root>/<name>-<UTC time> (after overrides).
Pipeline load_pipeline(const std::string& path, const std::vector<std::string>& overrides, std::string run_dir,
                       const std::string& bin_dir);

// Shell-quoted command line, for people and --dry-run.
std::string shell_join(const std::vector<std::string>& command);

}  // namespace hipode::launch
