#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include "trep/components/command_line.hpp"
#include "trep/components/config.hpp"
#include "trep/controller/pivs.hpp"
#include "trep/trajectory/trajectory.hpp"
#include "trep/deploy/launcher.hpp"

#include "trep/components/dds.hpp"

namespace trep::deploy {

namespace {
std::string resolve(const std::string& path, const std::string& root) {
  return std::filesystem::path(path).is_absolute() ? path : (std::filesystem::path(root) / path).string();
}

// A sweep's list: non-empty, each entry read by `read`, none twice (a variant run twice says nothing new).
template <class T, class Read>
std::vector<T> distinct_list(const config::Node& list, Read read) {
  if (!list.is_sequence() || list.size() == 0) list.fail("expected a non-empty list");
  std::vector<T> values;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const T value = read(list.at(i));
    if (std::find(values.begin(), values.end(), value) != values.end()) list.at(i).fail("listed twice");
    values.push_back(value);
  }
  return values;
}

SweepSpec load_sweep(const config::Node& s, const LaunchConfig& c, const std::string& root) {
  s.expect_only({"law", "radius_m", "friction_scale", "friction"});
  SweepSpec sweep;
  sweep.laws = distinct_list<std::string>(s["law"], [](const config::Node& n) {
    const std::string law = n.as_string();
    try {
      controller::parse_law(law);
    } catch (const std::invalid_argument& e) {
      n.fail(e.what());
    }
    return law;
  });
  if (s.has("radius_m")) {
    if (!c.plan_file.empty()) s["radius_m"].fail("varies the circle, but trajectory.plan replaces it");
    const model::TrepModel model = model::load_model(c.model_file);
    sweep.radii_m = distinct_list<double>(s["radius_m"], [&](const config::Node& n) {
      const double radius = n.as_in(kMinRadiusM, kMaxRadiusM);
      try {
        trajectory::checked_circle(model, radius);
      } catch (const std::invalid_argument& e) {
        n.fail(e.what());
      }
      return radius;
    });
  }
  const bool any_law_uses_friction = std::any_of(sweep.laws.begin(), sweep.laws.end(), [](const std::string& law) {
    return controller::uses_friction_model(controller::parse_law(law));
  });
  if (s.has("friction")) {
    sweep.friction = s["friction"].as_string();
    if (sweep.friction == "identified")
      s["friction"].fail("a sweep has no run to identify it from: name a friction model file (e.g. one trep-log friction wrote)");
    if (!any_law_uses_friction) s["friction"].fail("no law of sweep.law feeds forward a friction model (pivs_sr does)");
    sweep.friction = resolve(sweep.friction, root);
    if (!std::filesystem::is_regular_file(sweep.friction)) s["friction"].fail("no such file: " + sweep.friction);
  }
  if (s.has("friction_scale")) {
    if (sweep.friction.empty()) s["friction_scale"].fail("scales sweep.friction, which is not given");
    sweep.friction_scales =
        distinct_list<double>(s["friction_scale"], [](const config::Node& n) { return n.as_positive_up_to(10.0); });
  }
  return sweep;
}
}  // namespace

namespace {
// The hardware bridge joins this table when it lands.
const PlantProcess kPlants[] = {{"sim", "plant_sim", "plant_sim/trep_plant_sim", false},
                                {"hw", "hw_bridge", "hw_bridge/trep_hw_bridge", true}};
}  // namespace

const PlantProcess& plant_process(const std::string& key) {
  for (const PlantProcess& p : kPlants)
    if (key == p.key) return p;
  throw std::invalid_argument("unknown plant '" + key + "' (known: " + plant_keys() + ")");
}

std::string plant_keys() {
  std::string keys;
  for (const PlantProcess& p : kPlants) keys += (keys.empty() ? "" : ", ") + std::string(p.key);
  return keys;
}

void check_deployment(const std::string& deployment, const LaunchConfig& config) {
  if (deployment != kDeploymentProcesses && deployment != kDeploymentComposed)
    throw std::invalid_argument("expected " + std::string(kDeploymentProcesses) + " or " + kDeploymentComposed + ", got '" +
                                deployment + "'");
  if (deployment != kDeploymentComposed) return;
  // The container holds the simulated plant; the hardware path's bridge and emulator stay processes.
  if (plant_process(config.plant).hardware)
    throw std::invalid_argument("composed runs the simulated plant (plant: sim), not '" + config.plant + "'");
  if (!config.hosts.empty()) throw std::invalid_argument("composed runs the graph in one process: it cannot be split across hosts");
}

LaunchConfig load_launch_config(const std::string& path, const std::string& root) {
  const config::Node doc = config::Node::load_file(path);
  doc.expect_only({"deployment", "model", "qos", "domain_id", "graph", "clock", "lockstep", "cpus", "rt_priority", "plant", "hw", "security", "hosts", "discovery_server", "discovery_peers", "output_dir", "start_timeout_s", "run_timeout_s",
                   "trajectory", "runs", "sweep", "logger", "live_view", "scene", "plots", "plot_runs", "friction_identification"});
  LaunchConfig c;
  c.model_file = resolve(doc.get_string("model", "model/trep_r.yaml"), root);
  c.qos_file = resolve(doc.get_string("qos", "deploy/qos.xml"), root);
  c.domain_id = static_cast<int>(doc.get_int("domain_id", 0));
  if (c.domain_id < 0 || c.domain_id > 232) doc["domain_id"].fail("expected a domain id in 0..232");
  if (doc.has("graph")) {
    c.graph = doc["graph"].as_string();
    if (const std::string problem = dds::graph_id_problem(c.graph); !problem.empty()) doc["graph"].fail(problem);
  }
  c.clock = doc.has("clock") ? doc["clock"].as_choice({"lockstep", "realtime"}) : "lockstep";
  if (doc.has("lockstep")) {
    const config::Node l = doc["lockstep"];
    l.expect_only({"transport", "resend_after_s", "lose_every"});
    if (l.has("transport")) c.lockstep.transport = l["transport"].as_choice({"reliable", "best_effort"});
    if (l.has("resend_after_s")) {
      c.lockstep.resend_after_s = l["resend_after_s"].as_in(0, kMaxStartTimeoutS);
    }
    if (l.has("lose_every")) {
      c.lockstep.lose_every = l["lose_every"].as_int_in(0, 1000000);
      if (c.lockstep.lose_every == 1) l["lose_every"].fail("expected 0 (off) or at least 2");
      if (c.lockstep.lose_every > 0 && c.lockstep.resend_after_s == 0.0)
        l["lose_every"].fail("with resend_after_s: 0 the first lost sample would stall the run");
    }
  }
  if (doc.has("cpus")) {
    const config::Node cpus = doc["cpus"];
    auto cpu_list = [](const config::Node& list) {
      if (!list.is_sequence() || list.size() == 0) list.fail("expected a list of CPU numbers, e.g. [0]");
      std::vector<int> out;
      for (std::size_t i = 0; i < list.size(); ++i) {
        const int cpu = static_cast<int>(list.at(i).as_int_in(0, 1023));
        if (std::find(out.begin(), out.end(), cpu) != out.end()) list.at(i).fail("CPU " + std::to_string(cpu) + " is listed twice");
        out.push_back(cpu);
      }
      return out;
    };
    if (cpus.is_map()) {
      cpus.expect_only({"logger", "trajectory", "controller", "plant"});
      for (const std::string& key : kPlacementKeys)
        if (cpus.has(key)) c.cpus_of_placement[key] = cpu_list(cpus[key]);
    } else {
      c.cpus = cpu_list(cpus);
    }
  }
  c.rt_priority = static_cast<int>(doc.get_int("rt_priority", 80));
  if (c.rt_priority != 0 && (c.rt_priority < 2 || c.rt_priority > 98)) doc["rt_priority"].fail("expected 0 (off) or 2..98");
  c.plant = doc.get_string("plant", "sim");
  try {
    plant_process(c.plant);
  } catch (const std::invalid_argument& e) {
    doc["plant"].fail(e.what());
  }
  c.hw.device_file = resolve("hw_bridge/device.yaml", root);
  c.hw.emulator_config = resolve("hw_bridge/emulator.yaml", root);
  if (doc.has("hw")) {
    const config::Node h = doc["hw"];
    h.expect_only({"device", "emulator", "emulator_config", "emulator_initial_q_deg", "paced_timeout_s", "robot", "bind"});
    if (h.has("device")) c.hw.device_file = resolve(h["device"].as_string(), root);
    c.hw.emulator = h.get_bool("emulator", true);
    if (h.has("emulator_config")) c.hw.emulator_config = resolve(h["emulator_config"].as_string(), root);
    if (h.has("emulator_initial_q_deg")) {
      const auto q = h["emulator_initial_q_deg"].as_array_in<3>(-360.0, 360.0);
      c.hw.emulator_initial_q_deg.assign(q.begin(), q.end());
    }
    if (h.has("paced_timeout_s")) c.hw.paced_timeout_s = h["paced_timeout_s"].as_positive_up_to(60.0);
    c.hw.robot = h.get_string("robot", "");
    c.hw.bind = h.get_string("bind", "");
  }
  c.security.dir = resolve("out/security", root);
  if (doc.has("security")) {
    const config::Node s = doc["security"];
    s.expect_only({"enabled", "dir", "protection"});
    c.security.enabled = s.get_bool("enabled", false);
    if (s.has("dir")) c.security.dir = resolve(s["dir"].as_string(), root);
    if (s.has("protection")) c.security.protection = s["protection"].as_choice({"sign", "encrypt"});
  }
  if (doc.has("hosts")) {
    const config::Node h = doc["hosts"];
    std::map<std::string, std::string> placed;  // key -> host
    for (const std::string& host : h.keys()) {
      if (const std::string problem = dds::graph_id_problem(host); !problem.empty()) h[host].fail("host name: " + problem);
      const config::Node list = h[host];
      for (std::size_t i = 0; i < list.size(); ++i) {
        const std::string key = list.at(i).as_choice({"logger", "trajectory", "controller", "plant"});
        if (!placed.emplace(key, host).second) list.at(i).fail("'" + key + "' is placed on " + placed[key] + " already");
        c.hosts[host].push_back(key);
      }
    }
    for (const std::string& key : kPlacementKeys)
      if (!placed.count(key) && (key != "logger" || c.logger)) h.fail("'" + key + "' is on no host");
  }
  if (doc.has("discovery_server")) {
    const config::Node d = doc["discovery_server"];
    d.expect_only({"host", "address", "port"});
    c.discovery_server.host = d["host"].as_string();
    if (!c.hosts.count(c.discovery_server.host)) d["host"].fail("not a host of hosts:");
    c.discovery_server.address = d["address"].as_string();
    if (!is_ipv4_address(c.discovery_server.address)) d["address"].fail("expected an IPv4 address, e.g. 10.0.0.1");
    if (d.has("port")) c.discovery_server.port = static_cast<int>(d["port"].as_int_in(1024, 65535));
  }
  if (doc.has("discovery_peers")) {
    const config::Node p = doc["discovery_peers"];
    if (doc.has("discovery_server")) p.fail("a split graph finds its peers either through discovery_server or by discovery_peers, not both");
    if (c.hosts.empty()) p.fail("needs hosts: (the graph split across them)");
    std::map<std::string, std::string> host_of_address;
    for (const std::string& host : p.keys()) {
      if (!c.hosts.count(host)) p[host].fail("not a host of hosts:");
      const std::string address = p[host].as_string();
      if (!is_ipv4_address(address)) p[host].fail("expected an IPv4 address, e.g. 10.0.0.2");
      if (!host_of_address.emplace(address, host).second) p[host].fail("the address of " + host_of_address[address] + " too");
      c.discovery_peers[host] = address;
    }
    for (const auto& [host, keys] : c.hosts)
      if (!c.discovery_peers.count(host)) p.fail("host '" + host + "' has no address");
  }
  c.output_dir = resolve(doc.get_string("output_dir", "out/scenario"), root);
  if (doc.has("start_timeout_s")) c.start_timeout_s = doc["start_timeout_s"].as_positive_up_to(kMaxStartTimeoutS);
  if (doc.has("run_timeout_s")) c.run_timeout_s = doc["run_timeout_s"].as_positive_up_to(kMaxRunS);
  if (doc.has("trajectory")) {
    const config::Node t = doc["trajectory"];
    t.expect_only({"radius_m", "plan"});
    if (t.has("radius_m")) {
      c.radius_m = t["radius_m"].as_in(kMinRadiusM, kMaxRadiusM);
      try {
        trajectory::checked_circle(model::load_model(c.model_file), *c.radius_m);
      } catch (const std::invalid_argument& e) {
        t["radius_m"].fail(e.what());
      }
    }
    if (t.has("plan")) c.plan_file = resolve(t["plan"].as_string(), root);
  }
  if (doc.has("logger")) {
    const config::Node l = doc["logger"];
    l.expect_only({"enabled", "config"});
    c.logger = l.get_bool("enabled", true);
    if (l.has("config")) c.logger_config = resolve(l["config"].as_string(), root);
  }
  if (doc.has("live_view")) {
    const config::Node v = doc["live_view"];
    v.expect_only({"enabled", "address", "port"});
    c.live_view.enabled = v.get_bool("enabled", false);
    if (v.has("address")) {
      c.live_view.address = v["address"].as_string();
      if (const std::string problem = ip_address_problem(c.live_view.address); !problem.empty()) v["address"].fail(problem);
    }
    if (v.has("port")) c.live_view.port = static_cast<int>(v["port"].as_int_in(1, 65535));
  }
  if (doc.has("scene")) {
    const config::Node s = doc["scene"];
    s.expect_only({"enabled", "every"});
    c.scene.enabled = s.get_bool("enabled", true);
    if (s.has("every")) c.scene.every = static_cast<int>(s["every"].as_int_in(1, 100000));
    if (c.scene.enabled && !c.logger && s.has("enabled")) s["enabled"].fail("the scene is started with the logger (logger.enabled: true)");
  }
  c.plots = doc.get_bool("plots", true);
  if (doc.has("plot_runs")) {
    const config::Node p = doc["plot_runs"];
    for (std::size_t i = 0; i < p.size(); ++i) c.plot_runs.push_back(p.at(i).as_string());
  }
  if (doc.has("friction_identification")) {
    const config::Node f = doc["friction_identification"];
    f.expect_only({"from_run"});
    c.identify_friction_from = f["from_run"].as_string();
    if (!c.logger) f.fail("needs the logger (logger.enabled: true)");
  }
  // Before the sweep, which returns early: its variants run with the same deployment.
  if (doc.has("deployment")) {
    c.deployment = doc["deployment"].as_choice({kDeploymentProcesses, kDeploymentComposed});
    try {
      check_deployment(c.deployment, c);
    } catch (const std::invalid_argument& e) {
      doc["deployment"].fail(e.what());
    }
  }
  if (doc.has("sweep")) {
    const config::Node s = doc["sweep"];
    if (doc.has("runs")) s.fail("takes the place of runs: give one of them");
    if (c.clock != "lockstep") s.fail("variants run lockstep (deterministic, and parallel real-time runs would share the cores their deadlines need)");
    if (doc.has("friction_identification")) s.fail("has no runs to identify friction from (friction_identification)");
    if (doc.has("plot_runs")) s.fail("draws no Fig. 6 panels (plot_runs): trep-log plot draws a variant's log");
    if (c.live_view.enabled) doc["live_view"].fail("serves one graph, and a sweep's variants run side by side: give one of them");
    if (doc.has("scene") && doc["scene"].has("enabled") && c.scene.enabled)
      doc["scene"]["enabled"].fail("a sweep's variants run without the scene (trep-log play replays a variant's log)");
    c.scene.enabled = false;
    c.sweep = load_sweep(s, c, root);
    return c;
  }
  const config::Node runs = doc["runs"];
  if (!runs.is_sequence() || runs.size() == 0) runs.fail("expected a non-empty list of runs");
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const config::Node r = runs.at(i);
    r.expect_only({"law", "name", "clock", "friction", "friction_scale", "allow_safe_stop"});
    RunSpec spec;
    spec.law = r["law"].as_string();
    if (r.has("clock")) spec.clock = r["clock"].as_choice({"lockstep", "realtime"});
    spec.allow_safe_stop = r.get_bool("allow_safe_stop", false);
    spec.name = r.get_string("name", spec.law);
    spec.friction = r.get_string("friction", "");
    if (r.has("friction_scale")) spec.friction_scale = r["friction_scale"].as_positive_up_to(10.0);
    try {
      controller::parse_law(spec.law);
    } catch (const std::invalid_argument& e) {
      r["law"].fail(e.what());
    }
    for (const RunSpec& earlier : c.runs)
      if (earlier.name == spec.name) r["name"].fail("'" + spec.name + "' names an earlier run too");
    if (spec.friction == "identified") {
      bool identified_before = false;
      for (const RunSpec& earlier : c.runs) identified_before = identified_before || earlier.name == c.identify_friction_from;
      if (!identified_before) r["friction"].fail("'identified' needs friction_identification.from_run naming an earlier run");
    } else if (!spec.friction.empty()) {
      spec.friction = resolve(spec.friction, root);
    }
    c.runs.push_back(spec);
  }
  for (std::size_t i = 0; i < c.plot_runs.size(); ++i) {
    bool known = false;
    for (const RunSpec& r : c.runs) known = known || r.name == c.plot_runs[i];
    if (!known) doc["plot_runs"].at(i).fail("'" + c.plot_runs[i] + "' is not the name of a run");
  }
  return c;
}

}  // namespace trep::deploy
