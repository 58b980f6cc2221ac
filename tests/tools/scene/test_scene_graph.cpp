// trep_scene (tools/scene) on real DDS: bad flags and keys, a clean stop alone on SIGTERM, and a
// launched lockstep run whose log the reference TypeScript readers (tests/interop/read_scene.mjs:
// @mcap/core, @foxglove/omgidl-parser, @foxglove/omgidl-serialization) decode: every scene update
// from the log's own self-contained schema, its link poses equal to the joint angles of the
// PlantState of the same seq. And idl/foxglove/ is what @foxglove/schemas generates. Domains 200-202.
#include <gtest/gtest.h>
#include <signal.h>

#include <fmt/format.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "../../support/one_line_error.hpp"
#include "../../support/programs.hpp"
#include "trep/model/model.hpp"

using namespace trep::test_support;
using nlohmann::json;
using trep::ChildProcess;

namespace {

constexpr int kDomainFlags = 200;
constexpr int kDomainAlone = 201;
constexpr int kDomainRun = 202;

void expect_error(const ProgramResult& r, const std::string& needle) { trep::test_support::expect_error(r, 2, needle); }

std::vector<std::string> scene_argv(int domain, const std::vector<std::string>& flags) {
  return program_argv("tools/scene/trep_scene", domain, flags);
}

}  // namespace

TEST(SceneGraph, BadFlagsAndKeysAreOneLineAndExit2) {
  const DomainShmGuard shm_guard{kDomainFlags};
  expect_error(run_program(scene_argv(kDomainFlags, {"--every", "0"})), "--every");
  expect_error(run_program(scene_argv(kDomainFlags, {"--every", "often"})), "--every");
  expect_error(run_program(scene_argv(kDomainFlags, {"--path-points", "1"})), "--path-points");
  expect_error(run_program(scene_argv(kDomainFlags, {"--reference-points", "1e9"})), "--reference-points");
  expect_error(run_program(scene_argv(kDomainFlags, {"--peers", "trep_logger,trep_logger"})), "--peers");
  expect_error(run_program(scene_argv(kDomainFlags, {"--model", "/nonexistent/model.yaml"})), "model.yaml");
  expect_error(run_program(scene_argv(kDomainFlags, {"--colour"})), "--colour");
  const ProgramResult help = run_program(scene_argv(kDomainFlags, {"--help"}));
  EXPECT_EQ(help.status, 0);
  EXPECT_NE(help.out.find("trep/viz/scene"), std::string::npos) << help.out;

  TempDir dir;
  auto launch_with = [&](const std::string& scene_yaml) {
    write_file(dir.file("bad.yaml"), read_file(source("deploy/scenario.yaml")) + "\nscene:\n" + scene_yaml);
    return run_program(launcher_argv(dir.path(), kDomainFlags, {}, dir.file("bad.yaml")));
  };
  expect_error(launch_with("  every: 0\n"), "scene.every");
  expect_error(launch_with("  every: fast\n"), "scene.every");
  expect_error(launch_with("  enabled: maybe\n"), "scene.enabled");
  expect_error(launch_with("  colour: blue\n"), "colour");
  write_file(dir.file("no_logger.yaml"), "runs:\n  - {law: pivs}\nlogger:\n  enabled: false\nscene:\n  enabled: true\n");
  expect_error(run_program(launcher_argv(dir.path(), kDomainFlags, {}, dir.file("no_logger.yaml"))), "scene.enabled");
  write_file(dir.file("sweep.yaml"), "sweep:\n  law: [pivs, pinv]\nscene:\n  enabled: true\n");
  expect_error(run_program(launcher_argv(dir.path(), kDomainFlags, {}, dir.file("sweep.yaml"))), "scene.enabled");
  EXPECT_TRUE(processes_on_domain(kDomainFlags).empty());
}

TEST(SceneGraph, AloneItWaitsForStatesAndStopsCleanlyOnSigterm) {
  const DomainShmGuard shm_guard{kDomainAlone};
  TempDir dir;
  ChildProcess scene("trep_scene", scene_argv(kDomainAlone, {"--graph", "alone"}), {{"TREP_DOMAIN", std::to_string(kDomainAlone)}},
                     dir.file("scene.out"), dir.file("scene.err"));
  bool ready = false;
  for (int i = 0; i < 300 && !ready; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    ready = read_file(dir.file("scene.err")).find("an update on trep/viz/scene every 20") != std::string::npos;
  }
  ASSERT_TRUE(ready) << read_file(dir.file("scene.err"));
  const auto t0 = std::chrono::steady_clock::now();
  scene.send_signal(SIGTERM);
  const std::optional<int> status = scene.wait_for(std::chrono::seconds(5));
  ASSERT_TRUE(status.has_value()) << "trep_scene did not stop within 5 s of SIGTERM";
  EXPECT_EQ(*status, 0) << read_file(dir.file("scene.err"));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(3));
  EXPECT_TRUE(processes_on_domain(kDomainAlone).empty());
}

TEST(SceneGraph, ReferenceReadersDecodeTheLogsSceneAndItsLinksMatchTheStatesOfTheSameSeq) {
  const DomainShmGuard shm_guard{kDomainRun};
  TempDir out;
  const auto t0 = std::chrono::steady_clock::now();
  const ProgramResult run = run_program(launcher_argv(out.path(), kDomainRun, {"--law", "pivs", "--no-plots"}));
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(run.status, 0) << run.err;
  const std::string file = out.file("pivs.mcap");
  std::printf("lockstep pivs run with the logger and trep_scene: %.1f s wall, log %ju bytes\n", wall_s,
              static_cast<std::uintmax_t>(std::filesystem::file_size(file)));

  const trep::model::TrepModel model = trep::model::load_model(source("model/trep_r.yaml"));
  const std::string lengths = fmt::format("{:.17g},{:.17g},{:.17g}", model.params.links[0].length_m,
                                          model.params.links[1].length_m, model.params.links[2].length_m);
  const ProgramResult node = run_program({"/usr/bin/env", "node", source("tests/interop/read_scene.mjs"), file, lengths});
  ASSERT_EQ(node.status, 0) << node.out << node.err;
  const json summary = json::parse(node.out);
  std::printf("scene: %s\n", node.out.c_str());
  // 4,000 states, one update per 20: seq 0, 20, ..., 3980.
  EXPECT_EQ(summary.at("states").get<int>(), 4000);
  EXPECT_EQ(summary.at("scenes").get<int>(), 200);
  EXPECT_EQ(summary.at("checked").get<int>(), 200);
  EXPECT_EQ(summary.at("first_seq").get<int>(), 0);
  EXPECT_EQ(summary.at("last_seq").get<int>(), 3980);
  EXPECT_EQ(summary.at("seq_steps"), json::array({20}));
  EXPECT_LT(summary.at("max_error").get<double>(), 1e-9);

  // Every channel of the log, the scene included, decodes with the reference readers too.
  const ProgramResult all = run_program({"/usr/bin/env", "node", source("tests/interop/read_mcap.mjs"), file});
  ASSERT_EQ(all.status, 0) << all.err;
  EXPECT_EQ(json::parse(all.out).at("counts").at("trep/viz/scene").get<int>(), 200);
  // trep-log lists it with Foxglove's type, and decodes it from the log's IDL.
  const ProgramResult info = run_program({binary("tools/trep_log/trep-log"), "info", file});
  EXPECT_EQ(info.status, 0) << info.err;
  EXPECT_NE(info.out.find("foxglove::SceneUpdate"), std::string::npos) << info.out;
  const ProgramResult csv = run_program({binary("tools/trep_log/trep-log"), "export", file, "--topic", "trep/viz/scene"});
  EXPECT_EQ(csv.status, 0) << csv.err;
  EXPECT_EQ(std::count(csv.out.begin(), csv.out.end(), '\n'), 201) << csv.out.substr(0, 500);
  EXPECT_TRUE(processes_on_domain(kDomainRun).empty());
}

TEST(SceneIdl, IsWhatFoxgloveSchemasGenerates) {
  const ProgramResult check =
      run_program({"/usr/bin/env", "node", source("tests/interop/foxglove_idl.mjs"), "--check", source("idl/foxglove")});
  EXPECT_EQ(check.status, 0) << check.out << check.err;
}
