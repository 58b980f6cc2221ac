#include <filesystem>

#include <stdexcept>

#include "trep/components/config.hpp"
#include "trep/controller/pivs.hpp"
#include "trep/deploy/launcher.hpp"

namespace trep::deploy {

namespace {
std::string resolve(const std::string& path, const std::string& root) {
  return std::filesystem::path(path).is_absolute() ? path : (std::filesystem::path(root) / path).string();
}
}  // namespace

LaunchConfig load_launch_config(const std::string& path, const std::string& root) {
  const config::Node doc = config::Node::load_file(path);
  doc.expect_only({"model", "qos", "domain_id", "clock", "plant", "output_dir", "start_timeout_s", "run_timeout_s",
                   "trajectory", "runs", "logger", "plots"});
  LaunchConfig c;
  c.model_file = resolve(doc.get_string("model", "model/trep_r.yaml"), root);
  c.qos_file = resolve(doc.get_string("qos", "deploy/qos.xml"), root);
  c.domain_id = static_cast<int>(doc.get_int("domain_id", 0));
  if (c.domain_id < 0 || c.domain_id > 232) doc["domain_id"].fail("expected a domain id in 0..232");
  c.clock = doc.get_string("clock", "lockstep");
  if (c.clock != "lockstep" && c.clock != "realtime") doc["clock"].fail("expected lockstep or realtime, got '" + c.clock + "'");
  c.plant = doc.get_string("plant", "sim");
  if (c.plant != "sim") doc["plant"].fail("expected sim (the hardware bridge is not available yet), got '" + c.plant + "'");
  c.output_dir = resolve(doc.get_string("output_dir", "out/scenario"), root);
  if (doc.has("start_timeout_s")) c.start_timeout_s = doc["start_timeout_s"].as_positive();
  if (doc.has("run_timeout_s")) c.run_timeout_s = doc["run_timeout_s"].as_positive();
  if (doc.has("trajectory")) {
    const config::Node t = doc["trajectory"];
    t.expect_only({"radius_m", "plan"});
    if (t.has("radius_m")) c.radius_m = t["radius_m"].as_positive();
    if (t.has("plan")) c.plan_file = resolve(t["plan"].as_string(), root);
  }
  if (doc.has("logger")) {
    const config::Node l = doc["logger"];
    l.expect_only({"enabled", "config"});
    c.logger = l.get_bool("enabled", true);
    if (l.has("config")) c.logger_config = resolve(l["config"].as_string(), root);
  }
  c.plots = doc.get_bool("plots", true);
  const config::Node runs = doc["runs"];
  if (!runs.is_sequence() || runs.size() == 0) runs.fail("expected a non-empty list of runs");
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const config::Node r = runs.at(i);
    r.expect_only({"law"});
    RunSpec spec{r["law"].as_string()};
    try {
      controller::parse_law(spec.law);
    } catch (const std::invalid_argument& e) {
      r["law"].fail(e.what());
    }
    c.runs.push_back(spec);
  }
  return c;
}

}  // namespace trep::deploy
