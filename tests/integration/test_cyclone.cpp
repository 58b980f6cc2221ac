// Interoperability with another DDS implementation: a Cyclone DDS reader, its type support generated
// by idlc from our own idl/trep.idl, receives trep/plant/state from the real lockstep graph over UDP
// on loopback and decodes every field of every sample exactly as our logger recorded it; a Cyclone
// writer's states reach `trep-topic echo`.
#include <gtest/gtest.h>

#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "../support/programs.hpp"

using namespace trep::test_support;
using namespace std::chrono_literals;

namespace {

constexpr int kDomainCyclone = 140;
constexpr int kDomainCyclonePub = 141;
const std::string kGraph = "cyclone140";

}  // namespace

TEST(Cyclone, ReaderDecodesThePlantStatesTheLoggerRecorded) {
  const DomainShmGuard shm{kDomainCyclone};
  TempDir dir;
  // A line then a 10 s hold: 12000 lockstep periods, ~3 s of wall time, so Cyclone's discovery
  // (up to ~1 s on a loaded machine) misses only the start.
  const std::string config = write_line_and_hold_config(dir, 10);
  const std::string domain = std::to_string(kDomainCyclone);
  // Started first: it discovers the graph as it starts; TREP_DOMAIN marks it for the leftover check.
  trep::ChildProcess cyclone("cyclone_plant_state",
                             {binary("tests/integration/cyclone_plant_state"), "read", domain, "trep." + kGraph, "60"},
                             {{"TREP_DOMAIN", domain}}, dir.file("cyclone.csv"), dir.file("cyclone.err"));
  const ProgramResult run = run_program(
      launcher_argv(dir.path(), kDomainCyclone,
                    {"--law", "pivs", "--no-plots", "--qos", source("deploy/qos_udp.xml"), "--graph", kGraph},
                    config),
      {}, 300s);
  const auto cyclone_status = cyclone.wait_for(30s);
  const std::string cyclone_err = read_file(dir.file("cyclone.err"));
  ASSERT_EQ(run.status, 0) << run.err;
  ASSERT_TRUE(cyclone_status.has_value()) << "the Cyclone reader did not end with the graph\n" << cyclone_err;
  ASSERT_EQ(*cyclone_status, 0) << cyclone_err;
  // What Cyclone 0.10.2 printed while it rejected Fast DDS's TypeInformation.
  EXPECT_EQ(cyclone_err.find("invalid"), std::string::npos) << cyclone_err;

  const ProgramResult exported =
      run_program({binary("tools/trep_log/trep-log"), "export", dir.file("pivs.mcap"), "--topic", "trep/plant/state"});
  ASSERT_EQ(exported.status, 0) << exported.err;
  const Csv logged = parse_csv(exported.out);
  const Csv received = parse_csv(read_file(dir.file("cyclone.csv")));
  // The same columns as the log's (after its log time), so every field is compared.
  ASSERT_EQ(std::vector<std::string>(logged.columns.begin() + 1, logged.columns.end()), received.columns);
  std::map<std::string, std::vector<std::string>> log_by_seq;
  for (const auto& row : logged.rows) log_by_seq[row.at(1)] = std::vector<std::string>(row.begin() + 1, row.end());

  // Volatile: it gets what follows its match (measured: from seq 24..300, ~2900 under load).
  // Best-effort (passive, as trep-topic): UDP on loopback may drop a few, in order all the same.
  std::cout << cyclone_err;
  ASSERT_GE(logged.rows.size(), 11900u) << "a 12 s run at 1 kHz";
  ASSERT_GE(received.rows.size(), logged.rows.size() / 2) << cyclone_err;
  EXPECT_GE(received.number(received.rows.size() - 1, "seq"), 0.9 * logged.number(logged.rows.size() - 1, "seq"));
  std::size_t compared = 0;
  for (std::size_t i = 0; i < received.rows.size(); ++i) {
    const std::vector<std::string>& row = received.rows[i];
    if (i > 0) {
      ASSERT_GT(received.number(i, "seq"), received.number(i - 1, "seq")) << "row " << i;
    }
    const auto it = log_by_seq.find(row.at(0));
    if (it == log_by_seq.end()) continue;  // the recorder missed it (it is checked elsewhere): nothing to compare
    ASSERT_EQ(row, it->second) << "seq " << row.at(0);
    ++compared;
  }
  EXPECT_GE(compared, received.rows.size() - received.rows.size() / 100) << "states of Cyclone's not in the log";
  // Real motion, not zeros: the joints moved and the base deflected.
  EXPECT_NE(received.number(received.rows.size() - 1, "q[0]"), received.number(0, "q[0]"));
  EXPECT_NE(received.number(received.rows.size() / 2, "base_x_m"), 0.0);
  EXPECT_TRUE(processes_on_domain(kDomainCyclone).empty());
}

TEST(Cyclone, WriterReachesTrepTopicEcho) {
  const DomainShmGuard shm{kDomainCyclonePub};
  TempDir dir;
  const std::string domain = std::to_string(kDomainCyclonePub);
  trep::ChildProcess cyclone("cyclone_plant_state",
                             {binary("tests/integration/cyclone_plant_state"), "write", domain, "trep.cyclone141", "200", "30"},
                             {{"TREP_DOMAIN", domain}}, dir.file("cyclone.out"), dir.file("cyclone.err"));
  const ProgramResult echo =
      run_program({binary("tools/trep_topic/trep-topic"), "echo", "trep/plant/state", "--domain", domain, "--graph",
                   "cyclone141", "--qos", source("deploy/qos_udp.xml"), "--count", "5", "--json", "--timeout", "10"},
                  {{"TREP_DOMAIN", domain}}, 60s);
  cyclone.stop();
  ASSERT_EQ(echo.status, 0) << echo.err << read_file(dir.file("cyclone.err"));
  // Cyclone announces XTypes 1.3 type information, which Fast DDS 2.9 does not read: our compiled type.
  EXPECT_NE(echo.err.find("decoding trep::PlantState with trep's compiled types"), std::string::npos) << echo.err;
  std::istringstream lines(echo.out);
  std::vector<nlohmann::json> states;
  for (std::string line; std::getline(lines, line);) states.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(states.size(), 5u) << echo.out;
  for (std::size_t i = 0; i < states.size(); ++i) {
    const auto seq = states[i].at("seq").get<std::uint64_t>();
    if (i > 0) {
      EXPECT_EQ(seq, states[i - 1].at("seq").get<std::uint64_t>() + 1);
    }
    // The values the writer computes from seq, bit for bit.
    EXPECT_EQ(states[i].at("stamp_s").get<double>(), static_cast<double>(seq) / 1000.0);
    EXPECT_EQ(states[i].at("q"), nlohmann::json::array({static_cast<double>(seq) / 100.0, -0.5, 2e-3}));
    EXPECT_EQ(states[i].at("source"), "PLANT_HARDWARE");
    EXPECT_EQ(states[i].at("safe_stop"), false);
  }
  EXPECT_TRUE(processes_on_domain(kDomainCyclonePub).empty());
}
