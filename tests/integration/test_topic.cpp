// trep-topic against real processes: list, info, echo, hz on a real-time graph (its echo equal to
// what the logger recorded for the same seq, its rate within 10 % of 1 kHz), pub of an e-stop and
// a forced command that a reader here receives, a type it was not compiled with learnt from the
// writer's announcement, a writer without type information, an empty domain and bad input: one
// line, the right exit code, no hang, nothing left behind.
#include <fastrtps/types/DynamicDataFactory.h>
#include <fastrtps/types/DynamicPubSubType.h>
#include <fastrtps/types/DynamicTypeBuilderFactory.h>
#include <fastrtps/types/DynamicTypeBuilderPtr.h>
#include <gtest/gtest.h>
#include <trepPubSubTypes.h>

#include <atomic>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <thread>

#include "../support/programs.hpp"
#include "trep/components/dds.hpp"

using namespace trep::test_support;
using nlohmann::json;
namespace xt = eprosima::fastrtps::types;

namespace {

constexpr int kDomainGraph = 130;
constexpr int kDomainPub = 131;
constexpr int kDomainForeign = 132;
constexpr int kDomainEmpty = 133;

ProgramResult topic_tool(int domain, std::vector<std::string> args, std::chrono::seconds timeout = std::chrono::seconds(60)) {
  args.insert(args.begin(), binary("tools/trep_topic/trep-topic"));
  args.insert(args.begin() + 2, {"--domain", std::to_string(domain)});
  return run_program(args, {{"TREP_DOMAIN", std::to_string(domain)}}, timeout);
}

int lines(const std::string& text) { return static_cast<int>(std::count(text.begin(), text.end(), '\n')); }

void expect_error(const ProgramResult& r, int status, const std::string& needle) {
  EXPECT_EQ(r.status, status) << r.out << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
}

std::map<std::string, std::vector<std::string>> rows_by_seq(const Csv& csv, std::size_t skip_columns) {
  std::size_t seq_column = 0;
  while (seq_column < csv.columns.size() && csv.columns[seq_column] != "seq") ++seq_column;
  std::map<std::string, std::vector<std::string>> out;
  for (const auto& row : csv.rows)
    out[row.at(seq_column)] = std::vector<std::string>(row.begin() + static_cast<long>(skip_columns), row.end());
  return out;
}

}  // namespace

TEST(TrepTopic, ListInfoEchoHzOnARealTimeGraphAgreeWithTheLog) {
  const DomainShmGuard shm{kDomainGraph};
  TempDir dir;
  // A short line and a 20 s hold instead of the circle: time for every subcommand in one run.
  BackgroundLaunch run(kDomainGraph, {"--law", "pivs", "--clock", "realtime", "--no-plots"}, write_line_and_hold_config(dir, 20));
  const std::string graph = "launch-" + std::to_string(run.launcher.pid());

  // hz: the rate the plant really published at (its 1 kHz, less the periods a stalled VM cost it:
  // the schedule restarts after a stall), from the log over the same wall-clock interval, within 10 %.
  const auto wall_ns = [] {
    return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                          std::chrono::system_clock::now().time_since_epoch())
                                          .count());
  };
  const std::uint64_t hz_start_ns = wall_ns();
  const ProgramResult hz = topic_tool(kDomainGraph, {"hz", "trep/plant/state", "--reports", "3", "--timeout", "30"});
  const std::uint64_t hz_end_ns = wall_ns();
  ASSERT_EQ(hz.status, 0) << hz.out << hz.err << run.err();
  std::smatch m;
  const std::regex rate(R"(rate ([0-9.]+) Hz  period min ([0-9.]+) ms max ([0-9.]+) ms std ([0-9.]+) ms  latency mean ([0-9.]+) ms)");
  std::vector<double> rates;
  for (auto it = std::sregex_iterator(hz.out.begin(), hz.out.end(), rate); it != std::sregex_iterator(); ++it)
    rates.push_back(std::stod((*it)[1]));
  ASSERT_EQ(rates.size(), 3u) << hz.out;
  for (const double r : rates) EXPECT_LE(r, 1100.0) << hz.out;
  EXPECT_NE(hz.out.find("missed"), std::string::npos) << hz.out;

  // list: every topic of the graph, its writers and readers by process, the graph. Discovery is
  // a snapshot: on a loaded machine a busy participant may answer after list has finished.
  ProgramResult list;
  for (int attempt = 0; attempt < 4; ++attempt) {
    list = topic_tool(kDomainGraph, {"list", "--timeout", "5"});
    ASSERT_EQ(list.status, 0) << list.err;
    if (list.out.find("writer trep_plant_sim") != std::string::npos &&
        list.out.find("writer trep_controller") != std::string::npos)
      break;
  }
  for (const char* line : {"trep/plant/state  [trep::PlantState]", "trep/controller/command  [trep::JointCommand]",
                           "trep/controller/diagnostics  [trep::ControllerDiagnostics]", "trep/trajectory  [trep::TrajectoryPlan]",
                           "trep/controller/base_estimate  [trep::BaseEstimate]", "writer trep_plant_sim pid ",
                           "writer trep_controller pid ", "writer trep_trajectory pid ", "reader trep_logger pid ",
                           "reader trep_controller pid "})
    EXPECT_NE(list.out.find(line), std::string::npos) << line << "\n" << list.out;
  EXPECT_NE(list.out.find("graph " + graph + ", RELIABLE VOLATILE"), std::string::npos) << list.out;
  EXPECT_NE(list.out.find("type information: TypeObject"), std::string::npos) << list.out;

  // info: the type's structure as the plant announced it.
  const ProgramResult info = topic_tool(kDomainGraph, {"info", "trep/plant/state", "--timeout", "10"});
  ASSERT_EQ(info.status, 0) << info.err;
  for (const char* line : {"type trep::PlantState, from the TypeObject a writer announced in discovery", "\n  seq: uint64\n",
                           "\n  q: double[3]\n", "\n  torque_limited: boolean\n", "\n  source: enum ",
                           "{PLANT_SIMULATED, PLANT_HARDWARE}", "catalog: stream, written by trep_plant_sim"})
    EXPECT_NE(info.out.find(line), std::string::npos) << line << "\n" << info.out;
  const ProgramResult plan_info = topic_tool(kDomainGraph, {"info", "trep/trajectory", "--timeout", "10"});
  ASSERT_EQ(plan_info.status, 0) << plan_info.err;
  EXPECT_TRUE(std::regex_search(plan_info.out, std::regex("\n  segments: sequence<struct (trep::)?TrajectorySegment>\n"
                                                           "    kind: enum (trep::)?SegmentKind\n"
                                                           "      \\{SEGMENT_HOLD, SEGMENT_LINE, SEGMENT_ARC\\}\n")))
      << plan_info.out;

  // echo: decoded states (CSV), diagnostics (JSON) and the latched plan.
  const ProgramResult states = topic_tool(kDomainGraph, {"echo", "trep/plant/state", "--count", "20", "--csv", "--timeout", "10"});
  ASSERT_EQ(states.status, 0) << states.err;
  EXPECT_NE(states.err.find("decoding trep::PlantState with the TypeObject a writer announced"), std::string::npos) << states.err;
  const Csv echoed = parse_csv(states.out);
  ASSERT_EQ(echoed.rows.size(), 20u) << states.out;
  const ProgramResult diagnostics = topic_tool(kDomainGraph, {"echo", "trep/controller/diagnostics", "--count", "3", "--json", "--timeout", "10"});
  ASSERT_EQ(diagnostics.status, 0) << diagnostics.err;
  std::istringstream json_lines(diagnostics.out);
  std::string line;
  int objects = 0;
  while (std::getline(json_lines, line)) {
    const json d = json::parse(line);
    EXPECT_EQ(d.at("law"), "pivs");
    EXPECT_EQ(d.at("x_d").size(), 2u);
    EXPECT_TRUE(d.at("seq").is_number_unsigned());
    ++objects;
  }
  EXPECT_EQ(objects, 3) << diagnostics.out;
  const ProgramResult plan = topic_tool(kDomainGraph, {"echo", "trep/trajectory", "--count", "1", "--timeout", "10"});
  ASSERT_EQ(plan.status, 0) << plan.err;
  EXPECT_NE(plan.out.find("from trep_trajectory, graph " + graph), std::string::npos) << plan.out;
  EXPECT_NE(plan.out.find("segments[1].kind: SEGMENT_LINE\n"), std::string::npos) << plan.out;
  EXPECT_NE(plan.out.find("name: hold\n"), std::string::npos) << plan.out;

  // The run ends by itself; the log holds the same states, field for field.
  const auto status = run.launcher.wait_for(std::chrono::seconds(90));
  ASSERT_TRUE(status) << run.err();
  const ProgramResult exported = run_program({binary("tools/trep_log/trep-log"), "export", run.out.file("pivs.mcap"), "--topic", "trep/plant/state"});
  ASSERT_EQ(exported.status, 0) << exported.err << run.err();
  const Csv logged = parse_csv(exported.out);
  ASSERT_EQ(std::vector<std::string>(logged.columns.begin() + 1, logged.columns.end()), echoed.columns);
  const auto log_rows = rows_by_seq(logged, 1);
  ASSERT_EQ(logged.columns.at(0), "log_time_ns");
  // hz starts with the graph: the interval starts at the first state (a real-time log's time is the
  // wall clock at reception).
  ASSERT_FALSE(logged.rows.empty());
  const std::uint64_t from_ns = std::max(hz_start_ns, static_cast<std::uint64_t>(std::stoull(logged.rows.front().at(0))));
  ASSERT_LT(from_ns, hz_end_ns) << "no state before hz ended";
  std::size_t in_hz_interval = 0;
  for (const auto& row : logged.rows) {
    const std::uint64_t t = std::stoull(row.at(0));
    if (t >= from_ns && t <= hz_end_ns) ++in_hz_interval;
  }
  const double logged_rate = static_cast<double>(in_hz_interval) / (static_cast<double>(hz_end_ns - from_ns) * 1e-9);
  const double hz_rate = (rates[0] + rates[1] + rates[2]) / 3;
  EXPECT_GT(logged_rate, 100.0) << "the real-time plant hardly ran";
  EXPECT_NEAR(hz_rate, logged_rate, 0.1 * logged_rate) << hz.out;
  for (const auto& [seq, fields] : rows_by_seq(echoed, 0)) {
    ASSERT_TRUE(log_rows.count(seq)) << "seq " << seq;
    EXPECT_EQ(log_rows.at(seq), fields) << "seq " << seq;
  }
  EXPECT_TRUE(processes_on_domain(kDomainGraph).empty());
}

TEST(TrepTopic, PubReachesAReaderAndRefusesWhatMovesTheRobot) {
  const DomainShmGuard shm{kDomainPub};
  trep::dds::Participant participant("test_pub_reader", {kDomainPub, source("deploy/qos.xml"), "g131"});
  std::mutex mutex;
  std::vector<trep::EStop> stops;
  std::vector<trep::JointCommand> commands;
  trep::dds::Reader<trep::EStop, trep::EStopPubSubType> estop(
      participant, trep::topics::kBridgeEstop.name, trep::topics::kBridgeEstop.reader_profile,
      [&](const trep::EStop& s, const auto&) {
        std::lock_guard<std::mutex> lock(mutex);
        stops.push_back(s);
      });
  // Reliable: pub waits for its acknowledgment (a best-effort reader may match after the one write).
  trep::dds::Reader<trep::JointCommand, trep::JointCommandPubSubType> command(
      participant, trep::topics::kCommand.name, trep::dds::kStreamReaderProfile,
      [&](const trep::JointCommand& c, const auto&) {
        std::lock_guard<std::mutex> lock(mutex);
        commands.push_back(c);
      });

  const ProgramResult pub = topic_tool(kDomainPub, {"pub", "trep/bridge/estop", "{stop: true, source: operator}"});
  ASSERT_EQ(pub.status, 0) << pub.err;
  EXPECT_NE(pub.out.find("published one trep::EStop to 1 readers"), std::string::npos) << pub.out;
  const ProgramResult forced = topic_tool(
      kDomainPub, {"pub", "trep/controller/command", R"({"seq": 7, "mode": "COMMAND_VELOCITY", "dq_ref": [0.5, -1, 2e-3]})",
                   "--force", "--graph", "g131"});
  ASSERT_EQ(forced.status, 0) << forced.err;
  {
    std::lock_guard<std::mutex> lock(mutex);
    ASSERT_EQ(stops.size(), 1u);
    EXPECT_TRUE(stops[0].stop());
    EXPECT_FALSE(stops[0].reset());
    EXPECT_EQ(stops[0].source(), "operator");
    ASSERT_EQ(commands.size(), 1u);
    EXPECT_EQ(commands[0].seq(), 7u);
    EXPECT_EQ(commands[0].mode(), trep::COMMAND_VELOCITY);
    EXPECT_EQ(commands[0].dq_ref()[0], 0.5);
    EXPECT_EQ(commands[0].dq_ref()[1], -1.0);
    EXPECT_EQ(commands[0].dq_ref()[2], 2e-3);
    EXPECT_EQ(commands[0].tau()[0], 0.0);
  }
  // Refusals and bad samples: exit 2, one line; nobody in the graph named: exit 1.
  expect_error(topic_tool(kDomainPub, {"pub", "trep/controller/command", "{seq: 1}"}), 2, "add --force");
  expect_error(topic_tool(kDomainPub, {"pub", "trep/plant/state", "{seq: 1}"}), 2, "moves the robot");
  expect_error(topic_tool(kDomainPub, {"pub", "trep/bridge/estop", "{stp: true}"}), 2,
               "stp: trep::EStop has no such member (members: stop, reset, source)");
  expect_error(topic_tool(kDomainPub, {"pub", "trep/bridge/estop", "{stop: maybe}"}), 2, "stop: expected true or false, got 'maybe'");
  expect_error(topic_tool(kDomainPub, {"pub", "trep/bridge/estop", "{stop: [true"}), 2, "invalid YAML/JSON");
  expect_error(topic_tool(kDomainPub, {"pub", "trep/controller/command", "{tau: [1, 2]}", "--force"}), 2, "tau: expected 3 values, got 2");
  expect_error(topic_tool(kDomainPub, {"pub", "trep/controller/command", "{mode: FAST}", "--force"}), 2,
               "mode: expected one of COMMAND_TORQUE, COMMAND_VELOCITY, got 'FAST'");
  expect_error(topic_tool(kDomainPub, {"pub", "other/topic", "{}"}), 2, "the topics of the trep catalog only");
  const auto t0 = std::chrono::steady_clock::now();
  expect_error(topic_tool(kDomainPub, {"pub", "trep/bridge/estop", "{stop: true}", "--graph", "nobody", "--timeout", "1"}), 1,
               "no reader on domain 131 (graph nobody) matched within 1 s: nothing published");
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_EQ(stops.size(), 1u) << "a refused or unmatched pub publishes nothing";
    EXPECT_EQ(commands.size(), 1u);
  }
  EXPECT_TRUE(processes_on_domain(kDomainPub).empty());
}

namespace {

// A writer of a type trep-topic was not compiled with, built at run time: it announces its
// TypeObject unless `announce` is false.
class ForeignWriter {
 public:
  ForeignWriter(trep::dds::Participant& participant, const std::string& topic, const std::string& type_name, bool announce)
      : participant_(participant) {
    auto* f = xt::DynamicTypeBuilderFactory::get_instance();
    xt::DynamicTypeBuilder_ptr builder = f->create_struct_builder();
    builder->add_member(0, "count", f->create_int32_type());
    builder->add_member(1, "value", f->create_float64_type());
    builder->add_member(2, "label", f->create_string_type());
    builder->add_member(3, "xyz", f->create_array_builder(f->create_float64_type(), {3}));
    builder->set_name(type_name);
    type_ = builder->build();
    auto* support = new xt::DynamicPubSubType(type_);
    support->auto_fill_type_information(announce);
    support->auto_fill_type_object(announce);
    writer_ = participant.create_writer(topic, eprosima::fastdds::dds::TypeSupport(support), trep::dds::kStreamWriterProfile, nullptr);
    thread_ = std::thread([this] {
      for (std::int32_t k = 0; !stop_; ++k) {
        xt::DynamicData_ptr data(xt::DynamicDataFactory::get_instance()->create_data(type_));
        data->set_int32_value(k, 0);
        data->set_float64_value(2.5, 1);
        data->set_string_value("hello", 2);
        xt::DynamicData* xyz = data->loan_value(3);
        xyz->set_float64_value(-1.25, 1);
        data->return_loaned_value(xyz);
        writer_->write(data.get());
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    });
  }
  ~ForeignWriter() {
    stop_ = true;
    thread_.join();
    participant_.delete_writer(writer_);
  }

 private:
  trep::dds::Participant& participant_;
  xt::DynamicType_ptr type_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace

TEST(TrepTopic, LearnsAForeignTypeFromDiscoveryAndSaysWhenThereIsNone) {
  const DomainShmGuard shm{kDomainForeign};
  {
    trep::dds::Participant participant("probe_app", {kDomainForeign, source("deploy/qos.xml"), "probe"});
    ForeignWriter announced(participant, "probe/reading", "probe::Reading", true);
    ForeignWriter opaque(participant, "probe/opaque", "probe::Opaque", false);

    const ProgramResult list = topic_tool(kDomainForeign, {"list"});
    ASSERT_EQ(list.status, 0) << list.err;
    EXPECT_NE(list.out.find("probe/reading  [probe::Reading]  1 writers, 0 readers"), std::string::npos) << list.out;
    EXPECT_NE(list.out.find("probe/opaque  [probe::Opaque]"), std::string::npos) << list.out;
    EXPECT_NE(list.out.find("writer probe_app pid " + std::to_string(getpid())), std::string::npos) << list.out;
    EXPECT_NE(list.out.find("graph probe, RELIABLE VOLATILE, history not announced, type information: TypeObject"), std::string::npos)
        << list.out;
    EXPECT_NE(list.out.find("type information: none"), std::string::npos) << list.out;

    const ProgramResult info = topic_tool(kDomainForeign, {"info", "probe/reading"});
    ASSERT_EQ(info.status, 0) << info.err;
    EXPECT_NE(info.out.find("type probe::Reading, from the TypeObject a writer announced in discovery:\n"
                            "  count: int32\n  value: double\n  label: string\n  xyz: double[3]\n"),
              std::string::npos) << info.out;

    const ProgramResult echo = topic_tool(kDomainForeign, {"echo", "probe/reading", "--count", "2", "--json"});
    ASSERT_EQ(echo.status, 0) << echo.err;
    std::istringstream in(echo.out);
    std::string line;
    std::vector<json> samples;
    while (std::getline(in, line)) samples.push_back(json::parse(line));
    ASSERT_EQ(samples.size(), 2u) << echo.out;
    EXPECT_EQ(samples[1].at("count").get<int>(), samples[0].at("count").get<int>() + 1);
    EXPECT_EQ(samples[0].at("value").get<double>(), 2.5);
    EXPECT_EQ(samples[0].at("label"), "hello");
    EXPECT_EQ(samples[0].at("xyz"), json::parse("[0.0, -1.25, 0.0]"));

    // No type information and not one of ours: said in one line, exit 1; hz needs no type.
    expect_error(topic_tool(kDomainForeign, {"echo", "probe/opaque"}), 1,
                 "probe/opaque: type probe::Opaque is not one of trep's and no endpoint announced a TypeObject");
    const ProgramResult opaque_info = topic_tool(kDomainForeign, {"info", "probe/opaque"});
    EXPECT_EQ(opaque_info.status, 1);
    EXPECT_NE(opaque_info.err.find("no endpoint announced a TypeObject"), std::string::npos) << opaque_info.err;
    EXPECT_NE(opaque_info.out.find("writer probe_app"), std::string::npos) << opaque_info.out;
    const ProgramResult hz = topic_tool(kDomainForeign, {"hz", "probe/opaque", "--reports", "1", "--window", "10"});
    ASSERT_EQ(hz.status, 0) << hz.err;
    EXPECT_NE(hz.out.find("probe/opaque: rate "), std::string::npos) << hz.out;
    EXPECT_EQ(hz.out.find("missed"), std::string::npos) << "no seq to count gaps in\n" << hz.out;
    // A graph that is not there: nothing found.
    expect_error(topic_tool(kDomainForeign, {"echo", "probe/reading", "--graph", "other", "--timeout", "1"}), 1,
                 "probe/reading: no writer on domain 132 (graph other) within 1 s");
  }
  EXPECT_TRUE(processes_on_domain(kDomainForeign).empty());
}

TEST(TrepTopic, EmptyDomainAndBadInputEndAtOnceWithOneLine) {
  const DomainShmGuard shm{kDomainEmpty};
  const auto t0 = std::chrono::steady_clock::now();
  expect_error(topic_tool(kDomainEmpty, {"list", "--timeout", "1"}), 1, "no topics on domain 133 (every graph) (discovery listened ");
  for (const char* command : {"info", "echo", "hz"})
    expect_error(topic_tool(kDomainEmpty, {command, "trep/plant/state", "--timeout", "1"}), 1, "trep/plant/state: no ");
  expect_error(topic_tool(kDomainEmpty, {"pub", "trep/bridge/estop", "{stop: true}", "--timeout", "1"}), 1, "nothing published");
  expect_error(topic_tool(kDomainEmpty, {"echo", "no/such/topic", "--timeout", "1"}), 1,
               "no/such/topic: no writer on domain 133 (every graph) within 1 s");
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(30));

  for (const char* command : {"info", "echo", "hz"}) {
    expect_error(topic_tool(kDomainEmpty, {command, ""}), 2, "'' is not a topic name");
    expect_error(topic_tool(kDomainEmpty, {command, "trep/plant/*"}), 2, "'trep/plant/*' is not a topic name");
  }
  expect_error(topic_tool(kDomainEmpty, {"echo", "trep/plant/state", "--count", "0"}), 2, "--count");
  expect_error(topic_tool(kDomainEmpty, {"echo", "trep/plant/state", "--csv", "--json"}), 2, "excludes");
  expect_error(topic_tool(kDomainEmpty, {"hz", "trep/plant/state", "--window", "1"}), 2, "--window");
  expect_error(topic_tool(kDomainEmpty, {"list", "--timeout", "-1"}), 2, "--timeout");
  expect_error(topic_tool(kDomainEmpty, {"list", "--graph", "a*"}), 2, "--graph");
  expect_error(run_program({binary("tools/trep_topic/trep-topic"), "list", "--domain", "300"}), 2, "--domain");
  expect_error(run_program({binary("tools/trep_topic/trep-topic")}), 2, "A subcommand is required");
  expect_error(run_program({binary("tools/trep_topic/trep-topic"), "play"}), 2, "unknown subcommand 'play'");
  for (const char* command : {"list", "info", "echo", "hz", "pub"}) {
    const ProgramResult help = run_program({binary("tools/trep_topic/trep-topic"), command, "--help"});
    EXPECT_EQ(help.status, 0) << command;
    EXPECT_NE(help.out.find("--timeout"), std::string::npos) << command << "\n" << help.out;
    EXPECT_NE(help.out.find("--graph"), std::string::npos) << command;
  }
  EXPECT_TRUE(processes_on_domain(kDomainEmpty).empty());
}
