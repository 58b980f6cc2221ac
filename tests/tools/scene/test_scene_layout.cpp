// deploy/foxglove/trep_layout.json, the Foxglove layout of the scene and the Fig. 6 plots: JSON,
// every panel of its layout tree configured (and every configured panel shown), and every topic and
// message path it names a catalog topic and a member of that topic's IDL type.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <regex>
#include <set>

#include "../../support/programs.hpp"
#include "trep/components/topics.hpp"
#include "trep/inspect/decode.hpp"

using namespace trep::test_support;
using nlohmann::json;

namespace {

// The panel ids of a layout tree (a panel id, or {first, second, direction}).
void panels_of(const json& node, std::set<std::string>& out) {
  if (node.is_string()) {
    out.insert(node.get<std::string>());
    return;
  }
  ASSERT_TRUE(node.is_object() && node.contains("first") && node.contains("second")) << node.dump();
  panels_of(node.at("first"), out);
  panels_of(node.at("second"), out);
}

// "" if `path` ("trep/plant/state.q[0]") names a catalog topic and a member of its type, else why not.
std::string path_problem(const std::string& path) {
  static const std::regex form(R"(^([A-Za-z0-9_/]+)\.([A-Za-z0-9_.\[\]]+)$)");
  std::smatch m;
  if (!std::regex_match(path, m, form)) return "not topic.member";
  const trep::topics::Topic* topic = trep::topics::find(m[1]);
  if (topic == nullptr) return "no catalog topic " + m[1].str();
  const auto type = trep::inspect::compiled_type(topic->type_name);
  if (!type) return "no compiled type " + std::string(topic->type_name);
  const std::vector<std::uint8_t> sample = trep::inspect::encode_yaml(type, "{}");
  std::vector<trep::inspect::Field> fields;
  trep::inspect::DynamicDecoder(type).decode(sample.data(), sample.size(), fields);
  for (const trep::inspect::Field& f : fields)
    if (f.name == m[2]) return "";
  return "no member " + m[2].str() + " in " + topic->type_name;
}

}  // namespace

TEST(SceneLayout, PathProblemFindsWhatIsNotThere) {
  EXPECT_EQ(path_problem("trep/plant/state.q[2]"), "");
  EXPECT_NE(path_problem("trep/plant/state.q[3]"), "");
  EXPECT_NE(path_problem("trep/plant/state.qq[0]"), "");
  EXPECT_NE(path_problem("trep/plant/stat.q[0]"), "");
  EXPECT_NE(path_problem("trep/plant/state"), "");
}

TEST(SceneLayout, EveryPanelTopicAndMessagePathExists) {
  const json layout = json::parse(read_file(source("deploy/foxglove/trep_layout.json")));  // throws if not JSON
  const json& configs = layout.at("configById");
  std::set<std::string> shown;
  panels_of(layout.at("layout"), shown);
  std::set<std::string> configured;
  for (const auto& [id, config] : configs.items()) configured.insert(id);
  EXPECT_EQ(shown, configured) << "every configured panel is in the layout tree and the other way round";

  std::size_t paths = 0, scenes = 0;
  for (const auto& [id, config] : configs.items()) {
    if (id.rfind("Plot!", 0) == 0) {
      ASSERT_FALSE(config.at("paths").empty()) << id;
      for (const json& p : config.at("paths")) {
        const std::string value = p.at("value").get<std::string>();
        EXPECT_EQ(path_problem(value), "") << id << ": " << value;
        ++paths;
      }
    } else if (id.rfind("3D!", 0) == 0) {
      for (const auto& [topic, settings] : config.at("topics").items()) {
        const trep::topics::Topic* t = trep::topics::find(topic);
        ASSERT_NE(t, nullptr) << id << ": " << topic;
        EXPECT_STREQ(t->type_name, "foxglove::SceneUpdate") << id << ": " << topic;
        scenes += settings.at("visible").get<bool>() ? 1 : 0;
      }
    } else {
      ADD_FAILURE() << "a panel of a kind this test does not check: " << id;
    }
  }
  EXPECT_EQ(scenes, 1u) << "the 3D panel shows trep/viz/scene";
  // The Fig. 6 quantities: q, q'', x_b, det(J J^T), the tip error (the paths: the 3D panel).
  EXPECT_GE(paths, 10u);
}
