#include "pipeline.hpp"

#include <cctype>
#include <chrono>
#include <ctime>
#include <set>
#include <sstream>

namespace hipode::launch {

namespace {

const std::set<std::string> kTopLevel{"name",    "domain",         "network", "run_root", "status_vendor", "timeout",
                                      "grace",   "progress_every", "dataset", "stages",   "vars",
                                      "security", "hosts",         "host_timeout"};
const std::set<std::string> kStageKeys{"name", "role", "exe",  "script", "args",   "vendor",
                                       "after", "required", "bus", "env", "restart", "host"};

// A host name: also a file and DDS-friendly word.
bool good_host_name(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') return false;
  return true;
}

// "ADDR:PORT" with a port in 1..65535 (the address is resolved by the bus at start-up).
bool good_server_address(const std::string& text) {
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) return false;
  const std::string port = text.substr(colon + 1);
  if (port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos) return false;
  const long n = std::stol(port);
  return n >= 1 && n <= 65535;
}

// The syntax of a --network value (the bus checks it again; this reader must not depend on it).
std::string network_problem(const std::string& n) {
  if (n == "loopback" || n == "any" || n == "multicast") return "";
  const size_t eq = n.find('=');
  const std::string kind = n.substr(0, eq), list = eq == std::string::npos ? "" : n.substr(eq + 1);
  if ((kind == "peers" || kind == "discovery-server") && !list.empty()) {
    std::istringstream items(list);
    size_t count = 0;
    for (std::string item; std::getline(items, item, ',');) {
      ++count;
      if (item.empty()) return "'network: " + n + "' has an empty entry";
      if (kind == "discovery-server" && !good_server_address(item))
        return "'network: " + n + "': '" + item + "' is not ADDR:PORT";
    }
    if (count && list.back() != ',') return "";
    return "'network: " + n + "' has an empty entry";
  }
  return "'network' must be loopback, any (multicast), peers (the hosts' addresses), peers=ADDR[,ADDR...], "
         "discovery-server=ADDR:PORT[,...] or {discovery_server: HOST, port: PORT}, not '" + n + "'";
}

YAML::Node parse_value(const std::string& value) {
  try {
    YAML::Node n = YAML::Load(value);
    if (n.IsNull()) return YAML::Node(value);
    return n;
  } catch (const YAML::Exception&) {
    return YAML::Node(value);
  }
}

// --set key=value on the YAML tree (before it is read).
void apply_override(YAML::Node& root, const std::string& text) {
  const size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) throw PipelineError("--set '" + text + "': use key=value");
  std::string key = text.substr(0, eq);
  const YAML::Node value = parse_value(text.substr(eq + 1));
  if (key.rfind("stages.", 0) == 0) {
    const std::string rest = key.substr(7);
    const size_t dot = rest.rfind('.');
    if (dot == std::string::npos) throw PipelineError("--set '" + text + "': use stages.<stage>.<field>=value");
    const std::string stage = rest.substr(0, dot), field = rest.substr(dot + 1);
    if (!kStageKeys.count(field)) throw PipelineError("--set '" + text + "': a stage has no field '" + field + "'");
    YAML::Node stages = root["stages"];
    for (size_t i = 0; stages && i < stages.size(); ++i) {
      if (stages[i]["name"] && stages[i]["name"].as<std::string>() == stage) {
        YAML::Node s = stages[i];
        s[field] = value;
        return;
      }
    }
    throw PipelineError("--set '" + text + "': no stage named '" + stage + "'");
  }
  const size_t dot = key.find('.');
  const std::string head = key.substr(0, dot);
  if (!kTopLevel.count(head)) key = "vars." + key;  // a bare name is a variable
  YAML::Node node = root;
  std::vector<std::string> parts;
  std::istringstream s(key);
  for (std::string part; std::getline(s, part, '.');) parts.push_back(part);
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    if (!node[parts[i]] || !node[parts[i]].IsMap()) node[parts[i]] = YAML::Node(YAML::NodeType::Map);
    node.reset(node[parts[i]]);
  }
  node[parts.back()] = value;
}

std::string utc_stamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", &tm);
  return buf;
}

// ${key} -> vars[key]; an unknown ${key} is an error naming `where`.
std::string substitute(const std::string& text, const std::map<std::string, std::string>& vars, const std::string& where) {
  std::string out;
  size_t i = 0;
  while (i < text.size()) {
    const size_t open = text.find("${", i);
    if (open == std::string::npos) {
      out += text.substr(i);
      break;
    }
    const size_t close = text.find('}', open);
    if (close == std::string::npos) throw PipelineError(where + ": unterminated '${' in '" + text + "'");
    out += text.substr(i, open - i);
    const std::string key = text.substr(open + 2, close - open - 2);
    const auto it = vars.find(key);
    if (it == vars.end()) throw PipelineError(where + ": unknown substitution ${" + key + "} in '" + text + "'");
    out += it->second;
    i = close + 1;
  }
  return out;
}

std::string scalar(const YAML::Node& node, const std::string& key, const std::string& fallback = "") {
  if (!node[key]) return fallback;
  if (!node[key].IsScalar()) throw PipelineError("'" + key + "' must be a single value");
  return node[key].as<std::string>();
}

std::vector<std::string> string_list(const YAML::Node& node, const std::string& where) {
  std::vector<std::string> out;
  if (!node || node.IsNull()) return out;
  if (node.IsScalar()) {  // a string: split at white space
    std::istringstream s(node.as<std::string>());
    for (std::string w; s >> w;) out.push_back(w);
    return out;
  }
  if (!node.IsSequence()) throw PipelineError(where + " must be a list");
  for (const auto& item : node) {
    if (!item.IsScalar()) throw PipelineError(where + " must be a list of strings");
    out.push_back(item.as<std::string>());
  }
  return out;
}

double number(const YAML::Node& node, const std::string& key, double fallback) {
  if (!node[key]) return fallback;
  try {
    return node[key].as<double>();
  } catch (const YAML::Exception&) {
    throw PipelineError("'" + key + "' must be a number, not '" + node[key].as<std::string>() + "'");
  }
}

bool boolean(const YAML::Node& node, const std::string& key, bool fallback, const std::string& where) {
  if (!node[key]) return fallback;
  try {
    return node[key].as<bool>();
  } catch (const YAML::Exception&) {
    throw PipelineError(where + ": '" + key + "' must be true or false");
  }
}

}  // namespace

std::string Stage::program(const std::string& bin_dir) const {
  return exe.find('/') == std::string::npos ? bin_dir + "/" + exe : exe;
}

std::vector<std::string> Stage::command(const std::string& bin_dir, const Pipeline& pipeline) const {
  std::vector<std::string> out{program(bin_dir)};
  if (!script.empty()) out.push_back(script);  // an interpreter's script comes before the stage's options
  if (bus) {
    out.insert(out.end(), {"--dds", vendor, "--domain", std::to_string(pipeline.domain)});
    if (!pipeline.network.empty()) out.insert(out.end(), {"--network", pipeline.network});
    if (!pipeline.security_dir.empty())
      out.insert(out.end(), {"--security", pipeline.security_dir, "--identity", identity()});
  }
  out.insert(out.end(), args.begin(), args.end());
  return out;
}

std::string Stage::identity() const {
  std::string id = name;
  for (char& c : id)
    if (c == '/') c = '.';
  return id;
}

std::string Stage::security_role() const { return role == "tool" ? "consumer" : role; }

std::string Pipeline::security_problem() const {
  if (security_dir.empty()) return "";
  std::map<std::string, std::vector<std::string>> by_vendor;
  by_vendor[status_vendor].push_back("the launcher (status_vendor)");
  for (const Stage& s : stages)
    if (s.bus) by_vendor[s.vendor].push_back(s.name);
  if (by_vendor.size() == 1) return "";
  std::string who;
  for (const auto& [vendor, names] : by_vendor) {
    who += (who.empty() ? "" : "; ") + vendor + ": ";
    for (size_t i = 0; i < names.size(); ++i) who += (i ? ", " : "") + names[i];
  }
  return "a secured pipeline must run on one DDS vendor, and this one mixes them (" + who +
         "). The DDS Security handshake does not complete between Fast DDS 2.9 and Cyclone DDS 0.10 (Cyclone: "
         "\"Failed to convert octet sequence to ASN1 integer\": the two encode the key agreement's public key "
         "differently, eProsima/Fast-DDS#3802), so such participants would never match. Set every stage's vendor "
         "and status_vendor (or hipode-launch --dds) to one vendor, e.g. --set stages.<stage>.vendor=fastdds, "
         "or run it without security.";
}

const Stage* Pipeline::find(const std::string& stage) const {
  for (const Stage& s : stages)
    if (s.name == stage) return &s;
  return nullptr;
}

const Host* Pipeline::find_host(const std::string& host) const {
  for (const Host& h : hosts)
    if (h.name == host) return &h;
  return nullptr;
}

std::vector<std::string> Pipeline::discovery_command(const std::string& qos_dir) const {
  const Host* h = find_host(discovery_host);
  if (!h) return {};
  // Server id 0: the clients derive its GUID prefix from the id (bus/fastdds_backend.cpp). The profile
  // keeps the server on UDP, as its clients: the builtin transports leave segments in /dev/shm.
  return {"fastdds", "discovery", "-i", "0", "-l", h->address, "-p", std::to_string(discovery_port),
          "-x", "hipode_discovery_server@" + qos_dir + "/fastdds.xml"};
}

namespace {

Pipeline read_pipeline(const std::string& path, const std::vector<std::string>& overrides, std::string run_dir,
                       const std::string& bin_dir) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw PipelineError(path + ": " + e.what());
  }
  if (!root.IsMap()) throw PipelineError(path + ": not a YAML map");
  for (const auto& kv : root)
    if (!kTopLevel.count(kv.first.as<std::string>()))
      throw PipelineError(path + ": unknown key '" + kv.first.as<std::string>() + "'");
  for (const std::string& o : overrides) apply_override(root, o);

  Pipeline p;
  try {
    p.name = scalar(root, "name", p.name);
    const double domain = number(root, "domain", 0);
    if (domain < 0 || domain > 232 || domain != double(uint32_t(domain)))
      throw PipelineError("'domain' must be an integer in 0..232");
    p.domain = uint32_t(domain);
    p.host_timeout_s = number(root, "host_timeout", p.host_timeout_s);
    if (!(p.host_timeout_s > 0)) throw PipelineError("'host_timeout' must be a number of seconds > 0");
    // hosts: {NAME: ADDRESS, ...} or {NAME: {address: ADDRESS}, ...}
    if (const YAML::Node hosts = root["hosts"]) {
      if (!hosts.IsMap() || hosts.size() == 0) throw PipelineError("'hosts' must be a map of NAME: ADDRESS");
      for (const auto& kv : hosts) {
        Host h;
        h.name = kv.first.as<std::string>();
        if (!good_host_name(h.name))
          throw PipelineError("host name '" + h.name + "' must be 1-64 letters, digits, '-', '_' or '.'");
        if (kv.second.IsMap()) {
          for (const auto& f : kv.second)
            if (f.first.as<std::string>() != "address")
              throw PipelineError("hosts." + h.name + " has no key '" + f.first.as<std::string>() + "' (address)");
          h.address = scalar(kv.second, "address");
        } else if (kv.second.IsScalar()) {
          h.address = kv.second.as<std::string>();
        }
        if (h.address.empty() || h.address.find_first_of(" ,=:") != std::string::npos)
          throw PipelineError("hosts." + h.name + " must be an address (e.g. 10.0.0.1), or {address: ADDRESS}");
        p.hosts.push_back(h);
      }
    }
    // network: loopback | any | peers | peers=... | discovery-server=... | {discovery_server: HOST, port: N}
    if (const YAML::Node n = root["network"]; n && n.IsMap()) {
      for (const auto& kv : n)
        if (kv.first.as<std::string>() != "discovery_server" && kv.first.as<std::string>() != "port")
          throw PipelineError("network has no key '" + kv.first.as<std::string>() + "' (discovery_server, port)");
      p.discovery_host = scalar(n, "discovery_server");
      const double port = number(n, "port", p.discovery_port);
      if (port < 1 || port > 65535 || port != double(uint16_t(port)))
        throw PipelineError("network.port must be a port number, 1..65535");
      p.discovery_port = uint16_t(port);
      const Host* h = p.find_host(p.discovery_host);
      if (!h)
        throw PipelineError("network.discovery_server must name a host of 'hosts' (the one whose launcher starts "
                            "`fastdds discovery`), not '" + p.discovery_host + "'");
      p.network = "discovery-server=" + h->address + ":" + std::to_string(p.discovery_port);
    } else {
      p.network = scalar(root, "network");
      if (p.network == "peers") {
        if (p.hosts.empty())
          throw PipelineError("'network: peers' takes the peers from 'hosts', and there are none (add hosts, or "
                              "write network: peers=ADDR[,ADDR...])");
        p.network = "peers=";
        for (size_t i = 0; i < p.hosts.size(); ++i) p.network += (i ? "," : "") + p.hosts[i].address;
      }
      if (p.network == "multicast") p.network = "any";
      if (!p.network.empty())
        if (const std::string why = network_problem(p.network); !why.empty()) throw PipelineError(why);
    }
    p.run_root = scalar(root, "run_root", p.run_root);
    p.status_vendor = scalar(root, "status_vendor", p.status_vendor);
    p.timeout_s = number(root, "timeout", 0);
    p.grace_s = number(root, "grace", p.grace_s);
    p.progress_every_s = number(root, "progress_every", p.progress_every_s);
  } catch (const YAML::Exception& e) {
    throw PipelineError(path + ": " + e.what());
  } catch (const PipelineError& e) {
    throw PipelineError(path + ": " + e.what());
  }
  if (run_dir.empty()) run_dir = p.run_root + "/" + p.name + "-" + utc_stamp();

  std::map<std::string, std::string> vars{
      {"run_dir", run_dir}, {"domain", std::to_string(p.domain)}, {"name", p.name}, {"bin_dir", bin_dir}};
  if (root["vars"]) {
    if (!root["vars"].IsMap()) throw PipelineError(path + ": 'vars' must be a map");
    for (const auto& kv : root["vars"]) {
      const std::string key = kv.first.as<std::string>();
      if (vars.count(key) && !p.vars.count(key)) throw PipelineError(path + ": vars." + key + " would hide ${" + key + "}");
      p.vars[key] = kv.second.as<std::string>();
    }
    for (auto& [key, value] : p.vars) value = substitute(value, vars, path + ": vars." + key);
    vars.insert(p.vars.begin(), p.vars.end());
  }
  if (const YAML::Node d = root["dataset"]) {
    if (d.IsScalar()) {
      p.dataset = substitute(d.as<std::string>(), vars, path + ": dataset");
    } else {
      p.dataset = substitute(scalar(d, "path"), vars, path + ": dataset.path");
      for (const std::string& a : string_list(d["make"], path + ": dataset.make"))
        p.dataset_make.push_back(substitute(a, vars, path + ": dataset.make"));
    }
  }
  vars["dataset"] = p.dataset;
  // security: DIR, or {dir: DIR, make: [command...]}
  if (const YAML::Node sec = root["security"]) {
    if (sec.IsScalar()) {
      p.security_dir = substitute(sec.as<std::string>(), vars, path + ": security");
    } else if (sec.IsMap()) {
      for (const auto& kv : sec)
        if (kv.first.as<std::string>() != "dir" && kv.first.as<std::string>() != "make")
          throw PipelineError(path + ": security has no key '" + kv.first.as<std::string>() + "' (dir, make)");
      p.security_dir = substitute(scalar(sec, "dir"), vars, path + ": security.dir");
      for (const std::string& a : string_list(sec["make"], path + ": security.make"))
        p.security_make.push_back(substitute(a, vars, path + ": security.make"));
    }
    if (p.security_dir.empty()) throw PipelineError(path + ": security must name a folder (security: DIR or {dir: DIR})");
  }

  const YAML::Node stages = root["stages"];
  if (!stages || !stages.IsSequence() || stages.size() == 0) throw PipelineError(path + ": 'stages' must be a non-empty list");
  YAML::Node resolved_stages(YAML::NodeType::Sequence);
  for (size_t i = 0; i < stages.size(); ++i) {
    const YAML::Node s = stages[i];
    const std::string where = path + ": stage " + std::to_string(i + 1);
    if (!s.IsMap()) throw PipelineError(where + " must be a map");
    for (const auto& kv : s)
      if (!kStageKeys.count(kv.first.as<std::string>()))
        throw PipelineError(where + ": unknown key '" + kv.first.as<std::string>() + "'");
    Stage stage;
    try {
      stage.name = scalar(s, "name");
      stage.role = scalar(s, "role", "tool");
      stage.exe = scalar(s, "exe");
      stage.script = scalar(s, "script");
      stage.vendor = scalar(s, "vendor", "fastdds");
    } catch (const PipelineError& e) {
      throw PipelineError(where + ": " + e.what());
    }
    if (stage.name.empty()) throw PipelineError(where + ": 'name' is required");
    const std::string at = path + ": stage '" + stage.name + "'";
    if (p.find(stage.name)) throw PipelineError(at + ": two stages have this name");
    if (stage.exe.empty()) throw PipelineError(at + ": 'exe' is required");
    static const std::set<std::string> roles{"producer", "augmenter", "consumer", "tool"};
    if (!roles.count(stage.role)) throw PipelineError(at + ": role must be producer, augmenter, consumer or tool");
    if (stage.vendor != "fastdds" && stage.vendor != "cyclone") throw PipelineError(at + ": vendor must be fastdds or cyclone");
    stage.required = boolean(s, "required", true, at);
    // restart: never | on-failure, or {when: never | on-failure, tries: N, backoff: seconds}
    if (const YAML::Node r = s["restart"]) {
      const YAML::Node when = r.IsMap() ? r["when"] : r;
      const std::string policy = when && when.IsScalar() ? when.as<std::string>() : "";
      if (policy != "never" && policy != "on-failure")
        throw PipelineError(at + ": restart must be never or on-failure (or {when: ..., tries: N, backoff: seconds})");
      stage.restart.on_failure = policy == "on-failure";
      if (r.IsMap()) {
        for (const auto& kv : r)
          if (kv.first.as<std::string>() != "when" && kv.first.as<std::string>() != "tries" &&
              kv.first.as<std::string>() != "backoff")
            throw PipelineError(at + ": restart has no key '" + kv.first.as<std::string>() + "' (when, tries, backoff)");
        try {
          if (r["tries"]) stage.restart.tries = r["tries"].as<int>();
          if (r["backoff"]) stage.restart.backoff_s = r["backoff"].as<double>();
        } catch (const YAML::Exception&) {
          throw PipelineError(at + ": restart.tries must be an integer and restart.backoff a number of seconds");
        }
        if (stage.restart.tries < 1 || stage.restart.tries > 100 || !(stage.restart.backoff_s >= 0))
          throw PipelineError(at + ": restart.tries must lie in 1..100 and restart.backoff be >= 0");
      }
    }
    stage.bus = boolean(s, "bus", true, at);
    stage.host = scalar(s, "host");
    if (p.hosts.empty() && !stage.host.empty())
      throw PipelineError(at + ": 'host: " + stage.host + "' but the description has no 'hosts' (add hosts: {" +
                          stage.host + ": ADDRESS, ...})");
    if (!p.hosts.empty() && !p.find_host(stage.host)) {
      std::string names;
      for (const Host& h : p.hosts) names += (names.empty() ? "" : ", ") + h.name;
      throw PipelineError(at + (stage.host.empty() ? ": 'host' is required when the description has hosts ("
                                                   : ": host '" + stage.host + "' is none of the hosts (") +
                          names + ")");
    }
    if (p.network.rfind("discovery-server=", 0) == 0 && stage.bus && stage.vendor == "cyclone")
      throw PipelineError(at + ": vendor cyclone cannot join a Fast DDS discovery server (Cyclone DDS has no "
                          "discovery-server client); use network: peers (unicast discovery between the hosts, "
                          "both vendors), or vendor fastdds");
    std::map<std::string, std::string> stage_vars = vars;
    stage_vars["stage"] = stage.name;
    stage_vars["vendor"] = stage.vendor;
    stage.script = substitute(stage.script, stage_vars, at + ": script");
    for (const std::string& a : string_list(s["args"], at + ": args")) stage.args.push_back(substitute(a, stage_vars, at));
    if (const YAML::Node env = s["env"]) {
      if (!env.IsMap()) throw PipelineError(at + ": 'env' must be a map of NAME: value");
      for (const auto& kv : env) {
        const std::string key = kv.first.as<std::string>();
        if (key.empty() || key.find('=') != std::string::npos) throw PipelineError(at + ": bad env name '" + key + "'");
        stage.environment.push_back(key + "=" + substitute(kv.second.as<std::string>(), stage_vars, at + ": env." + key));
      }
    }
    for (const std::string& a : string_list(s["after"], at + ": after")) {
      Dependency d;
      d.stage = a;
      const size_t colon = a.rfind(':');
      if (colon != std::string::npos) {
        const std::string when = a.substr(colon + 1);
        if (when != "ready" && when != "done") throw PipelineError(at + ": after '" + a + "': use <stage>, <stage>:ready or <stage>:done");
        d.stage = a.substr(0, colon);
        d.until_done = when == "done";
      }
      stage.after.push_back(d);
    }
    p.stages.push_back(stage);
  }
  for (const Stage& s : p.stages)
    for (const Dependency& d : s.after) {
      if (!p.find(d.stage)) throw PipelineError(path + ": stage '" + s.name + "' is after '" + d.stage + "', which is no stage");
      if (d.stage == s.name) throw PipelineError(path + ": stage '" + s.name + "' is after itself");
    }
  // No cycles: every stage must become startable in some order.
  {
    std::set<std::string> placed;
    for (bool progress = true; progress && placed.size() < p.stages.size();) {
      progress = false;
      for (const Stage& s : p.stages) {
        if (placed.count(s.name)) continue;
        bool ok = true;
        for (const Dependency& d : s.after) ok &= placed.count(d.stage) > 0;
        if (ok) placed.insert(s.name), progress = true;
      }
    }
    if (placed.size() < p.stages.size()) throw PipelineError(path + ": the stages' 'after' form a cycle");
  }

  // The resolved description, as run.
  YAML::Node r(YAML::NodeType::Map);
  r["name"] = p.name;
  r["source"] = path;
  r["domain"] = p.domain;
  if (!p.network.empty()) r["network"] = p.network;
  for (const Host& h : p.hosts) r["hosts"][h.name] = h.address;
  if (!p.discovery_host.empty()) {
    r["discovery_server"]["host"] = p.discovery_host;
    r["discovery_server"]["port"] = p.discovery_port;
  }
  if (!p.hosts.empty()) r["host_timeout"] = p.host_timeout_s;
  r["run_dir"] = run_dir;
  r["status_vendor"] = p.status_vendor;
  r["timeout"] = p.timeout_s;
  r["grace"] = p.grace_s;
  r["bin_dir"] = bin_dir;
  for (const auto& [k, v] : p.vars) r["vars"][k] = v;
  if (!p.dataset.empty()) {
    r["dataset"]["path"] = p.dataset;
    if (!p.dataset_make.empty()) r["dataset"]["make"] = p.dataset_make;
  }
  if (!p.security_dir.empty()) {
    r["security"]["dir"] = p.security_dir;
    if (!p.security_make.empty()) r["security"]["make"] = p.security_make;
  }
  for (const std::string& o : overrides) r["overrides"].push_back(o);
  for (const Stage& s : p.stages) {
    YAML::Node n(YAML::NodeType::Map);
    n["name"] = s.name;
    n["role"] = s.role;
    n["vendor"] = s.vendor;
    if (!s.host.empty()) n["host"] = s.host;
    n["required"] = s.required;
    if (s.restart.on_failure)
      n["restart"] = YAML::Load("{when: on-failure, tries: " + std::to_string(s.restart.tries) +
                                ", backoff: " + std::to_string(s.restart.backoff_s) + "}");
    for (const Dependency& d : s.after) n["after"].push_back(d.stage + (d.until_done ? ":done" : ":ready"));
    n["command"] = s.command(bin_dir, p);
    for (const std::string& e : s.environment) n["env"].push_back(e);
    r["stages"].push_back(n);
  }
  p.resolved = r;
  p.run_dir = run_dir;
  return p;
}

}  // namespace

Pipeline load_pipeline(const std::string& path, const std::vector<std::string>& overrides, std::string run_dir,
                       const std::string& bin_dir) {
  try {
    return read_pipeline(path, overrides, std::move(run_dir), bin_dir);
  } catch (const YAML::Exception& e) {
    // A value of the wrong shape anywhere (a map where a string belongs, ...): named, not a crash.
    throw PipelineError(path + ": " + e.what());
  }
}

std::string shell_join(const std::vector<std::string>& command) {
  std::string out;
  for (const std::string& a : command) {
    if (!out.empty()) out += ' ';
    const bool plain = !a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"
                                                         "-_./=:,+@%") == std::string::npos;
    if (plain) {
      out += a;
    } else {
      out += '\'';
      for (char c : a) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
      out += '\'';
    }
  }
  return out;
}

}  // namespace hipode::launch
