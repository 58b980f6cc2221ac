// The grants deploy/security/make_security.sh signs agree with the topic catalog: every process
// the catalog lists as a topic's writer or reader holds that grant, and no role publishes a topic
// the catalog does not let it write.
#include <fnmatch.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include "../support/programs.hpp"
#include "trep/components/topics.hpp"

using namespace trep::test_support;

namespace {

struct Grant {
  std::vector<std::string> publish, subscribe;  // topic patterns
};

std::vector<std::string> topics_in(const std::string& xml, const std::string& section) {
  std::vector<std::string> out;
  const std::size_t begin = xml.find("<" + section + ">"), end = xml.find("</" + section + ">");
  if (begin == std::string::npos) return out;
  const std::string body = xml.substr(begin, end - begin);
  const std::regex topic("<topic>([^<]*)</topic>");
  for (auto it = std::sregex_iterator(body.begin(), body.end(), topic); it != std::sregex_iterator(); ++it)
    out.push_back((*it)[1]);
  return out;
}

bool allows(const std::vector<std::string>& patterns, const std::string& topic) {
  for (const std::string& p : patterns)
    if (fnmatch(p.c_str(), topic.c_str(), 0) == 0) return true;
  return false;
}

// The catalog's process lists as roles: "tools" are trep-topic (reads) and the operator (e-stop).
std::vector<std::string> roles_of(const std::string& list, bool writers) {
  if (list == "every process of the graph")
    return {"trep_trajectory", "trep_controller", "trep_plant_sim", "trep_hw_bridge", "trep_logger", "trep_live_view", "trep_scene"};
  std::vector<std::string> roles;
  std::stringstream ss(list);
  std::string name;
  while (std::getline(ss, name, ',')) {
    name.erase(0, name.find_first_not_of(' '));
    if (name == "tools") {
      roles.push_back(writers ? "trep_operator" : "trep_topic");
    } else {
      roles.push_back(name);
    }
  }
  return roles;
}

}  // namespace

TEST(Grants, AgreeWithTheTopicCatalog) {
  TempDir dir("trep_grants");
  const ProgramResult made = run_program({source("deploy/security/make_security.sh"), dir.path()});
  ASSERT_EQ(made.status, 0) << made.err;
  std::map<std::string, Grant> grants;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    const std::filesystem::path xml = entry.path() / "permissions.xml";
    if (!std::filesystem::exists(xml)) continue;
    const std::string text = read_file(xml.string());
    grants[entry.path().filename().string()] = {topics_in(text, "publish"), topics_in(text, "subscribe")};
    struct stat key {};
    ASSERT_EQ(stat((entry.path() / "key.pem").c_str(), &key), 0);
    EXPECT_EQ(key.st_mode & 0777, 0600u) << entry.path() << ": a private key only its owner reads";
  }
  ASSERT_GE(grants.size(), 8u);
  for (const trep::topics::Topic* t : trep::topics::all()) {
    for (const std::string& role : roles_of(t->written_by, true)) {
      ASSERT_TRUE(grants.count(role)) << role << " writes " << t->name << " but has no identity";
      EXPECT_TRUE(allows(grants[role].publish, t->name)) << role << " may not publish " << t->name;
    }
    for (const std::string& role : roles_of(t->read_by, false)) {
      ASSERT_TRUE(grants.count(role)) << role << " reads " << t->name << " but has no identity";
      EXPECT_TRUE(allows(grants[role].subscribe, t->name)) << role << " may not subscribe to " << t->name;
    }
  }
  // Nothing more than the catalog says for what moves the robot (trep_log_play publishes into
  // the replay graph's partition only).
  for (const auto& [role, grant] : grants) {
    if (role == "trep_log_play") continue;
    for (const trep::topics::Topic* t : {&trep::topics::kCommand, &trep::topics::kPlantState}) {
      if (allows(grant.publish, t->name)) {
        EXPECT_TRUE(trep::topics::written_by(*t, role)) << role << " may publish " << t->name;
      }
    }
  }
  EXPECT_NE(read_file(dir.file("trep_log_play/permissions.xml")).find("<partition>trep.replay</partition>"), std::string::npos);
  EXPECT_EQ(std::filesystem::status(dir.file("private/identity_ca.key")).permissions() & std::filesystem::perms::others_read,
            std::filesystem::perms::none);
}
