// trep_bench: every performance figure of the stack in one run (issue 12), printed and, with
// --json, written to a file. Each figure carries its target and a pass flag.
//   - DDS ping-pong, listener to listener on both sides as the lockstep loop replies, with the
//     graph's topics and QoS, reliable and best-effort; bare, and with a logger-role reader
//   - the plant step (Simbody) and the control laws alone, with their heap allocations
//   - the lockstep scenario through trep_launch, without and with the logger, timed by the
//     plant's own lifecycle reports (DDS source timestamps)
//   - the MCAP writer and the recorder under a flood (their benches, as child processes)
//   - 1 kHz real time of the sim plant beside cyclictest, every law quiet and pivs with one core
//     under stress-ng;
//     the hardware bridge's real time through trep_bridge_bench
//   - a sweep's throughput: four scenario runs through trep_launch one at a time and two at a time
#include <sched.h>
#include <sys/utsname.h>
#include <trepPubSubTypes.h>
#include <unistd.h>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <numeric>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "bench_stats.hpp"
#include "circle_plan.hpp"
#include "cyclictest.hpp"
#include "trep/components/realtime.hpp"
#include "trep/components/app.hpp"
#include "trep/components/dds.hpp"
#include "trep/components/paths.hpp"
#include "trep/components/process.hpp"
#include "trep/components/shm_files.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/components/temp_dir.hpp"
#include "trep/components/topics.hpp"
#include "trep/controller/laws.hpp"
#include "trep/controller/pivs.hpp"
#include "trep/hw_bridge/bridge_backend.hpp"
#include "trep/hw_bridge/device_config.hpp"
#include "trep/logger/mcap.hpp"
#include "trep/model/model.hpp"
#include "trep/plant_sim/simbody_plant.hpp"
#include "trep/trajectory/trajectory.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using json = nlohmann::ordered_json;
using trep::bench::Spread;
using trep::bench::Stats;
using trep::bench::spread_of;
using trep::bench::summarize;
using trep::controller::LawDiagnostics;
using trep::controller::TaskReference;
using trep::controller::TorqueCommand;

// The scenario's message rate and the flood bench's target multiple of it.
constexpr double kScenarioRate_msg_s = 3000.0;
constexpr double kRecorderTargetMultiple = 50.0;
// The plant's participant, whose lifecycle reports time the lockstep loop.
constexpr const char* kPlantParticipant = "trep_plant_sim";

struct BenchOptions {
  std::string command_line;  // as run, for the record
  bool quick = false;
  bool strict = false;
  std::string json_file;
  int repetitions = 5;
  int round_trips = 5000;
  int warmup = 500;
  long law_calls = 1000000;
  double rt_seconds = 60;
  int rt_priority = 80;
  std::vector<std::string> only;
  // The laws of the quiet real-time runs (pivs first: pivs_sr's friction is identified from it).
  std::vector<std::string> rt_laws = {"pivs", "pinv", "pivs_velocity", "pinv_velocity", "scvs", "pivs_sr"};
  bool wants(const std::string& part) const {
    return only.empty() || std::find(only.begin(), only.end(), part) != only.end();
  }
};

// How many domains the bench uses from --domain on (ping-pong, lockstep, flood, real time, bridge,
// and the sweep's two jobs).
constexpr int kDomainsUsed = 7;
// The sweep throughput: this many jobs against one, the target on 2 cores (issue 12, part 4).
constexpr int kSweepJobs = 2;
constexpr double kSweepSpeedupTarget = 1.6;
// --only live_view: the viewer's TCP port, and how much slower a lockstep step may be with one client.
constexpr int kLiveViewBenchPort = 18799;
constexpr double kLiveViewStepRatioTarget = 1.1;
// The composed lockstep run's real-time factor (issue 12, part 3; the physics alone allows ~20 here).
constexpr double kComposedRtfTarget = 15.0;
// The hardware bridge's loop in-process (its allocations per period): this many paced periods.
constexpr std::uint64_t kBridgeLoopPeriods = 5000;
// Its first periods, counted apart: the bridge's one-off switch to running (status, log) is there.
constexpr std::uint64_t kBridgeLoopStartPeriods = 10;

double micros(Clock::duration d) { return std::chrono::duration<double, std::micro>(d).count(); }

void progress(const std::string& what) { std::fprintf(stderr, "trep_bench: %s\n", what.c_str()); }

void throw_if_interrupted() {
  if (trep::Shutdown::requested()) throw std::runtime_error("interrupted");
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string tail_lines(const std::string& text, std::size_t n) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  std::string out;
  for (std::size_t i = lines.size() > n ? lines.size() - n : 0; i < lines.size(); ++i) out += lines[i] + "\n";
  return out;
}

// Waits for `child` to exit; stops it (and throws) on Ctrl-C or after `timeout`.
int wait_child(trep::ChildProcess& child, std::chrono::seconds timeout) {
  const auto deadline = Clock::now() + timeout;
  for (;;) {
    if (const auto status = child.poll()) return *status;
    if (trep::Shutdown::wait_for(20ms)) {
      child.stop(5000ms);
      throw std::runtime_error("interrupted");
    }
    if (Clock::now() > deadline) {
      child.stop(5000ms);
      throw std::runtime_error(child.name() + " did not finish within " + std::to_string(timeout.count()) + " s");
    }
  }
}

// A child bench that writes its figures with --json FILE: runs it and returns them.
json run_json_child(const std::string& name, std::vector<std::string> argv, std::chrono::seconds timeout,
                    bool nonzero_ok = false) {
  trep::TempDir tmp("trep_bench_child");
  argv.push_back("--json");
  argv.push_back(tmp.file("out.json"));
  trep::ChildProcess child(name, argv, {}, tmp.file("stdout"), tmp.file("stderr"));
  const int status = wait_child(child, timeout);
  if (status != 0 && !(nonzero_ok && fs::exists(tmp.file("out.json"))))
    throw std::runtime_error(name + " failed (" + trep::ChildProcess::describe(status) + "): " +
                             tail_lines(read_text(tmp.file("stderr")) + read_text(tmp.file("stdout")), 3));
  std::ifstream in(tmp.file("out.json"));
  return json::parse(in);
}

// Targets and figures

struct Target {
  enum class Kind { None, AtMost, AtLeast, Below };
  Kind kind = Kind::None;
  double bound = 0;
  std::string source;  // where it comes from

  static Target none() { return {}; }
  static Target at_most(double bound, std::string source) { return {Kind::AtMost, bound, std::move(source)}; }
  static Target at_least(double bound, std::string source) { return {Kind::AtLeast, bound, std::move(source)}; }
  static Target below(double bound, std::string source) { return {Kind::Below, bound, std::move(source)}; }

  std::string text() const {
    if (kind == Kind::None) return "none";
    char number[64];
    std::snprintf(number, sizeof number, "%.6g", bound);
    const char* op = kind == Kind::AtMost ? "<= " : kind == Kind::AtLeast ? ">= " : "< ";
    return op + std::string(number) + " (" + source + ")";
  }
  // null when there is no target: no verdict.
  json pass(double value) const {
    if (kind == Kind::None) return nullptr;
    if (!std::isfinite(value)) return false;
    if (kind == Kind::AtMost) return value <= bound;
    if (kind == Kind::AtLeast) return value >= bound;
    return value < bound;
  }
};

// One number over the repetitions: the median, its spread, and the verdict on the median.
json scalar_figure(const Spread& s, const std::string& unit, std::optional<bool> logger, const Target& target,
                   const std::string& what) {
  json f = {{"value", s.median}, {"min", s.min}, {"max", s.max}, {"unit", unit}, {"repetitions", s.n}};
  f["logger"] = logger ? json(*logger) : json(nullptr);
  f["target"] = target.text();
  f["pass"] = target.pass(s.median);
  f["what"] = what;
  return f;
}

// Several statistics of one distribution (p50, p99, mean or max), each the median over the
// repetitions with its spread; the target judges `judged`.
json stats_figure(const std::vector<std::pair<std::string, Spread>>& fields, const std::string& unit,
                  std::optional<bool> logger, const Target& target, const std::string& judged, const std::string& what) {
  json f = json::object();
  json spread = json::object();
  double judged_value = NAN;
  std::size_t n = 0;
  for (const auto& [name, s] : fields) {
    f[name] = s.median;
    spread[name] = {s.min, s.max};
    if (name == judged) judged_value = s.median;
    n = std::max(n, s.n);
  }
  f["spread_min_max"] = spread;
  f["unit"] = unit;
  f["repetitions"] = n;
  f["logger"] = logger ? json(*logger) : json(nullptr);
  f["target"] = target.kind == Target::Kind::None ? "none" : judged + " " + target.text();
  f["pass"] = target.pass(judged_value);
  f["what"] = what;
  return f;
}

// A figure that could not be measured: a missed target if it had one.
json failed_figure(const std::string& error, const Target& target) {
  json f = {{"error", error}, {"target", target.text()}};
  f["pass"] = target.kind == Target::Kind::None ? json(nullptr) : json(false);
  return f;
}

// p50, p99 and mean of each repetition's distribution, as spreads over the repetitions.
std::vector<std::pair<std::string, Spread>> p50_p99_mean(const std::vector<Stats>& reps, double scale = 1.0) {
  std::vector<double> p50, p99, mean;
  for (const Stats& s : reps) {
    p50.push_back(s.median * scale);
    p99.push_back(s.p99 * scale);
    mean.push_back(s.mean * scale);
  }
  return {{"p50", spread_of(p50)}, {"p99", spread_of(p99)}, {"mean", spread_of(mean)}};
}

// Runs `measure` (which fills `figures`) and turns a failure other than Ctrl-C into a failed figure
// at `path` (keys, resolved afterwards: `measure` may have moved the nodes).
void measured(json& figures, const std::vector<std::string>& path, const Target& target,
              const std::function<void()>& measure) {
  try {
    measure();
  } catch (const std::exception& e) {
    throw_if_interrupted();
    std::string name;
    json* node = &figures;
    for (const std::string& key : path) {
      node = &(*node)[key];
      name += (name.empty() ? "" : ".") + key;
    }
    progress(name + ": " + e.what());
    *node = failed_figure(e.what(), target);
  }
}

// DDS ping-pong: the lockstep loop's round trip without the plant and the law

// BestEffortLoop: the loop's own readers (controller's state, plant's command) best-effort, the
// logger's reliable (the lockstep transport `best_effort`, which resends by seq).
enum class Delivery { Reliable, BestEffort, BestEffortLoop };
const char* delivery_name(Delivery d) {
  return d == Delivery::Reliable ? "reliable" : d == Delivery::BestEffort ? "best_effort" : "best_effort_loop";
}
Delivery parse_delivery(const std::string& name) {
  if (name == "reliable") return Delivery::Reliable;
  if (name == "best_effort") return Delivery::BestEffort;
  if (name == "best_effort_loop") return Delivery::BestEffortLoop;
  throw std::invalid_argument("--reliability: expected reliable, best_effort or best_effort_loop, got '" + name + "'");
}
// The graph's reader profile of the per-period topics for the loop's readers and for the logger's.
const char* stream_reader_profile(Delivery d) {
  return d == Delivery::Reliable ? trep::topics::kPlantState.reader_profile : trep::dds::kStreamBestEffortReaderProfile;
}
const char* observer_reader_profile(Delivery d) {
  return d == Delivery::BestEffort ? trep::dds::kStreamBestEffortReaderProfile : trep::topics::kPlantState.reader_profile;
}

using StateWriter = trep::dds::Writer<trep::PlantState, trep::PlantStatePubSubType>;
using StateReader = trep::dds::Reader<trep::PlantState, trep::PlantStatePubSubType>;
using CommandWriter = trep::dds::Writer<trep::JointCommand, trep::JointCommandPubSubType>;
using CommandReader = trep::dds::Reader<trep::JointCommand, trep::JointCommandPubSubType>;

// The controller's role: answers each state from inside its state listener, under a lock, as
// trep_controller does, once all `command_readers` have matched (the controller waits for them too).
int run_controller_role(trep::dds::DdsOptions dds, Delivery delivery, int command_readers) {
  dds.identity = trep::dds::kControllerParticipant;  // with --security: the controller's grants
  trep::dds::Participant participant("trep_bench_controller", dds);
  CommandWriter commands(participant, trep::topics::kCommand.name, trep::topics::kCommand.writer_profile);
  std::mutex mutex;
  trep::JointCommand command;
  command.mode(trep::COMMAND_TORQUE);
  StateReader states(participant, trep::topics::kPlantState.name, stream_reader_profile(delivery),
                     [&](const trep::PlantState& state, const auto&) {
                       if (commands.matched() < command_readers) return;
                       std::lock_guard<std::mutex> lock(mutex);
                       command.seq(state.seq());
                       command.stamp_s(state.stamp_s());
                       command.tau(state.tau_applied());
                       commands.write(command);
                     });
  trep::Shutdown::wait();
  return 0;
}

// The logger's role: a passive participant reading state and command, as trep_logger does.
int run_logger_role(trep::dds::DdsOptions dds, Delivery delivery) {
  dds.identity = "trep_logger";
  trep::dds::Participant participant("trep_bench_logger", dds);
  std::atomic<std::uint64_t> received{0};
  StateReader states(participant, trep::topics::kPlantState.name, observer_reader_profile(delivery),
                     [&](const trep::PlantState&, const auto&) { ++received; });
  CommandReader commands(participant, trep::topics::kCommand.name, observer_reader_profile(delivery),
                         [&](const trep::JointCommand&, const auto&) { ++received; });
  trep::Shutdown::wait();
  return 0;
}

trep::PlantState sample_state() {
  trep::PlantState s;
  s.stamp_s(1.234);
  s.q({2.436, -1.941, 1.798});
  s.dq({0.12, -0.34, 0.56});
  s.base_x_m(1.5e-4);
  s.base_dx_m_s(-2.1e-3);
  s.base_ddx_m_s2(0.37);
  s.tau_applied({0.8, -0.4, 0.2});
  return s;
}

// The plant's role: its command listener writes the next state, as the lockstep plant steps and
// publishes inside it. A round trip is the time from one state's write to the next one's.
trep::dds::DdsOptions with_identity(trep::dds::DdsOptions dds, const std::string& identity) {
  dds.identity = identity;
  return dds;
}

class PingPongPlant {
 public:
  PingPongPlant(const trep::dds::DdsOptions& dds, Delivery delivery, std::size_t states)
      : delivery_(delivery),
        state_(sample_state()),
        write_times_(states),
        resent_(states, false),
        participant_("trep_bench_plant", with_identity(dds, kPlantParticipant)),
        state_writer_(participant_, trep::topics::kPlantState.name, trep::topics::kPlantState.writer_profile),
        command_reader_(participant_, trep::topics::kCommand.name, stream_reader_profile(delivery),
                        [this](const trep::JointCommand& c, const auto&) { on_command(c.seq()); }) {}

  const StateWriter& state_writer() const { return state_writer_; }
  const CommandReader& command_reader() const { return command_reader_; }
  std::size_t sample_bytes() const { return trep::PlantState::getCdrSerializedSize(state_) + 4; }

  // Runs every round trip; the main thread only starts the loop and resends a state whose answer
  // did not come (the peer not matched yet, or a best-effort loss): it never joins the timed path.
  void run() {
    std::unique_lock<std::mutex> lock(mutex_);
    send(0);
    std::uint64_t seen = progress_;
    auto last_progress = Clock::now();
    while (!done_) {
      done_changed_.wait_for(lock, 100ms);
      if (done_) break;
      lock.unlock();
      throw_if_interrupted();
      lock.lock();
      if (progress_ != seen) {
        seen = progress_;
        last_progress = Clock::now();
        continue;
      }
      // Reliable delivery loses nothing once the first answer came: a stall there is an error.
      if (current_ == 0 || delivery_ != Delivery::Reliable) {
        resent_[current_] = true;
        ++resends_;
        send(current_);
      }
      if (Clock::now() - last_progress > 20s)
        throw std::runtime_error("no answer to state " + std::to_string(current_) + " within 20 s");
    }
  }

  // Round trips k -> k+1 from `warmup` on, leaving out those around a resent state.
  std::vector<double> round_trips_us(std::size_t warmup) const {
    std::vector<double> rtt;
    for (std::size_t k = warmup; k + 1 < write_times_.size(); ++k)
      if (!resent_[k] && !resent_[k + 1]) rtt.push_back(micros(write_times_[k + 1] - write_times_[k]));
    return rtt;
  }
  std::uint64_t resends() const { return resends_; }

 private:
  void on_command(std::uint64_t seq) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (done_ || seq != current_) return;  // the answer to a resent state came twice
    if (current_ + 1 == write_times_.size()) {
      done_ = true;
      done_changed_.notify_all();
      return;
    }
    send(current_ + 1);
  }
  void send(std::uint64_t seq) {
    current_ = seq;
    ++progress_;
    state_.seq(seq);
    write_times_[seq] = Clock::now();
    state_writer_.write(state_);
  }

  // The loop's data outlives the DDS endpoints, whose listeners use it.
  std::mutex mutex_;
  std::condition_variable done_changed_;
  const Delivery delivery_;
  trep::PlantState state_;
  std::vector<Clock::time_point> write_times_;
  std::vector<bool> resent_;
  std::uint64_t current_ = 0, progress_ = 0, resends_ = 0;
  bool done_ = false;
  trep::dds::Participant participant_;
  StateWriter state_writer_;
  CommandReader command_reader_;
};

struct PingPongRun {
  Stats rtt_us;
  std::size_t sample_bytes = 0;
  std::uint64_t resends = 0;
};

std::string unique_graph(const std::string& what) {
  static int count = 0;
  return "bench-" + what + "-" + std::to_string(getpid()) + "-" + std::to_string(++count);
}

// One ping-pong: the controller's role in a child process, and with `logger_role` a third process
// reading state and command, so the state writer has the matched readers of a run with the logger.
PingPongRun run_pingpong_once(const BenchOptions& options, const trep::dds::DdsOptions& base, Delivery delivery,
                              bool logger_role, const std::string& self) {
  trep::dds::DdsOptions dds = base;
  dds.graph = unique_graph("pingpong");
  const int readers = logger_role ? 2 : 1;
  PingPongPlant plant(dds, delivery, static_cast<std::size_t>(options.warmup + options.round_trips) + 1);
  std::vector<std::string> common = {"--domain", std::to_string(dds.domain_id), "--qos", dds.qos_file,
                                     "--graph", dds.graph, "--log-level", "warn", "--reliability",
                                     delivery_name(delivery)};
  if (!dds.security_dir.empty()) common.insert(common.end(), {"--security", dds.security_dir});
  auto role_argv = [&](const std::string& role, std::vector<std::string> extra) {
    std::vector<std::string> argv = {self, "--role", role};
    argv.insert(argv.end(), common.begin(), common.end());
    argv.insert(argv.end(), extra.begin(), extra.end());
    return argv;
  };
  trep::ChildProcess controller("controller role", role_argv("controller", {"--command-readers", std::to_string(readers)}));
  std::optional<trep::ChildProcess> logger;
  if (logger_role) logger.emplace("logger role", role_argv("logger", {}));
  if (!plant.state_writer().wait_for_readers(readers, 20s) || !plant.command_reader().wait_for_writers(1, 20s))
    throw std::runtime_error("the ping-pong peers did not match within 20 s (state readers " +
                             std::to_string(plant.state_writer().matched()) + " of " + std::to_string(readers) +
                             ", command writers " + std::to_string(plant.command_reader().matched()) + ")");
  plant.run();
  PingPongRun run;
  run.rtt_us = summarize(plant.round_trips_us(static_cast<std::size_t>(options.warmup)));
  run.sample_bytes = plant.sample_bytes();
  run.resends = plant.resends();
  for (trep::ChildProcess* child : {&controller, logger ? &*logger : nullptr}) {
    if (child == nullptr) continue;
    const int status = child->stop(3000ms);
    if (status != 0) throw std::runtime_error(child->name() + " did not exit cleanly: " + trep::ChildProcess::describe(status));
  }
  return run;
}
// Closed loop: plant steps timed, law inputs recorded

struct LawInput {
  trep::model::RobotState state;
  double base_ddx_m_s2 = 0;
  TaskReference ref;
};

// What one plant call costs beyond its time: heap allocations and the integrator's work.
struct PlantWork {
  std::uint64_t allocations = 0;
  double realizations_per_period = 0;
  double steps_per_period = 0;
  std::int64_t max_realizations = 0;  // in one period
  std::int64_t rejected_steps = 0;    // attempted but not taken, over the run
};

class PlantWorkMeter {
 public:
  explicit PlantWorkMeter(const trep::plant_sim::SimbodyPlant& plant) : plant_(plant) {}
  void begin() {
    counts_ = plant_.integrator_counts();
    allocations_ = trep::bench::allocation_count();
  }
  void end() {
    work_.allocations += trep::bench::allocation_count() - allocations_;
    const auto now = plant_.integrator_counts();
    const std::int64_t realizations = now.realizations - counts_.realizations;
    work_.max_realizations = std::max(work_.max_realizations, realizations);
    realizations_ += realizations;
    steps_ += now.steps_taken - counts_.steps_taken;
    work_.rejected_steps += (now.steps_attempted - counts_.steps_attempted) - (now.steps_taken - counts_.steps_taken);
    ++periods_;
  }
  PlantWork result() const {
    PlantWork w = work_;
    w.realizations_per_period = static_cast<double>(realizations_) / std::max<std::int64_t>(periods_, 1);
    w.steps_per_period = static_cast<double>(steps_) / std::max<std::int64_t>(periods_, 1);
    return w;
  }

 private:
  const trep::plant_sim::SimbodyPlant& plant_;
  trep::plant_sim::SimbodyPlant::IntegratorCounts counts_;
  std::uint64_t allocations_ = 0;
  std::int64_t realizations_ = 0, steps_ = 0, periods_ = 0;
  PlantWork work_;
};

struct ClosedLoop {
  std::vector<LawInput> inputs;
  Stats step_us;
  PlantWork work;
  double accuracy = 0;
  double period_s = 0;
  double max_abs_base_x_m = 0;
};

// The hardware bridge's loop in this process (read, write, advance: what the plant driver calls
// every period) against a paced trep_robot_emulator child, with no DDS: its heap allocations per
// period (this process's, every thread) and its step time. Homing and the settle come first.
struct BridgeLoop {
  Stats step_us;
  double allocations_per_step = 0;        // after the first kBridgeLoopStartPeriods
  std::uint64_t allocations_at_start = 0;  // in those (the bridge switches to running there)
  std::uint64_t periods = 0;
};

BridgeLoop run_bridge_loop(const trep::model::TrepModel& model, const fs::path& build_dir, int domain, std::uint64_t periods) {
  namespace hw = trep::hw_bridge;
  hw::BridgeOptions options;
  options.connect_timeout_s = 10;
  hw::load_bridge_device(options, model, trep::source_path("hw_bridge/device.yaml"));
  options.device.robot = hw::emulated_robot_endpoint(domain);  // the launcher's ports for the domain
  options.device.bridge = hw::emulated_bridge_endpoint(domain);
  trep::TempDir dir("trep_bench_bridge");
  trep::ChildProcess robot("trep_robot_emulator",
                           {(build_dir / "hw_bridge/trep_robot_emulator").string(), "--paced", "--port",
                            std::to_string(options.device.robot.port), "--bridge", options.device.bridge.to_string(), "--duration", "600"},
                           {}, dir.file("robot.out"), dir.file("robot.err"));
  hw::BridgeBackend bridge(options);
  using trep::plant::Status;
  if (bridge.configure() != Status::Ok || bridge.activate() != Status::Ok)
    throw std::runtime_error("bridge loop: " + bridge.last_error() + "; robot: " + read_text(dir.file("robot.err")));
  trep::plant::Sample sample;
  trep::plant::Command command;
  command.mode = trep::plant::CommandMode::Velocity;
  std::vector<double> step_us;
  step_us.reserve(periods);
  const std::uint64_t allocations_before = trep::bench::allocation_count();
  std::uint64_t allocations_at_start = 0;
  for (std::uint64_t k = 0; k < periods; ++k) {
    const auto t0 = Clock::now();
    if (bridge.read(sample) != Status::Ok || bridge.write(command) != Status::Ok || bridge.advance() != Status::Ok)
      throw std::runtime_error("bridge loop, period " + std::to_string(k) + ": " + bridge.last_error());
    step_us.push_back(micros(Clock::now() - t0));
    if (k + 1 == kBridgeLoopStartPeriods) allocations_at_start = trep::bench::allocation_count() - allocations_before;
  }
  const std::uint64_t allocations = trep::bench::allocation_count() - allocations_before - allocations_at_start;
  bridge.deactivate();
  robot.stop(std::chrono::milliseconds(2000));
  BridgeLoop loop;
  loop.step_us = summarize(step_us);
  loop.periods = periods;
  loop.allocations_at_start = allocations_at_start;
  loop.allocations_per_step = static_cast<double>(allocations) / static_cast<double>(periods - kBridgeLoopStartPeriods);
  return loop;
}

// The graph's loop without DDS: the controller's reference at plant time, the plant's state.
ClosedLoop run_closed_loop(const trep::model::TrepModel& model) {
  const trep::plant_sim::PlantOptions plant_options;
  trep::plant_sim::SimbodyPlant plant(model.params, plant_options);
  plant.reset(model.initial_state);
  const trep::trajectory::Plan plan = trep::trajectory::circle_scenario(
      trep::model::tip_position(model.params, model.initial_state.base_x_m, model.initial_state.q), model.circle,
      model.circle.radius_m);
  const trep::controller::PivsGains& gains = model.gains;
  const std::size_t steps = model.scenario_periods();

  ClosedLoop loop;
  loop.accuracy = plant_options.integrator_accuracy;
  loop.period_s = model.control_period_s;
  loop.inputs.reserve(steps);
  std::vector<double> step_us;
  step_us.reserve(steps);
  TorqueCommand command;
  LawDiagnostics diag;
  PlantWorkMeter meter(plant);
  for (std::size_t k = 0; k < steps; ++k) {
    LawInput in;
    in.state = plant.state();
    in.base_ddx_m_s2 = plant.base_acceleration_m_s2();
    in.ref = trep::trajectory::evaluate(plan, plant.time_s());
    trep::controller::pivs_torque(model.params, gains, in.state, in.base_ddx_m_s2, in.ref, command, diag);
    loop.inputs.push_back(in);
    loop.max_abs_base_x_m = std::max(loop.max_abs_base_x_m, std::abs(in.state.base_x_m));
    meter.begin();
    const auto t0 = Clock::now();
    plant.step(command.tau, model.control_period_s);
    const auto t1 = Clock::now();
    meter.end();
    step_us.push_back(micros(t1 - t0));
    if ((k & 255) == 0) throw_if_interrupted();
  }
  loop.step_us = summarize(std::move(step_us));
  loop.work = meter.result();
  return loop;
}

struct VelocityLoop {
  Stats step_us;
  PlantWork work;
  double max_abs_base_x_m = 0;
  double max_tip_error_m = 0;
  std::size_t limited_periods = 0;
};

// The scenario under the velocity law (pivs_velocity) through the plant's joint rate servo, as
// the graph runs it: SimbodyPlant::step_velocity timed.
VelocityLoop run_velocity_loop(const trep::model::TrepModel& model) {
  trep::plant_sim::PlantOptions plant_options;
  plant_options.velocity_servo = model.velocity_servo;
  trep::plant_sim::SimbodyPlant plant(model.params, plant_options);
  plant.reset(model.initial_state);
  const trep::trajectory::Plan plan = trep::trajectory::circle_scenario(
      trep::model::tip_position(model.params, model.initial_state.base_x_m, model.initial_state.q), model.circle,
      model.circle.radius_m);
  const trep::controller::LawParams params = trep::controller::law_params(model);
  const std::size_t steps = model.scenario_periods();

  VelocityLoop loop;
  std::vector<double> step_us;
  step_us.reserve(steps);
  trep::controller::LawOutput out;
  PlantWorkMeter meter(plant);
  for (std::size_t k = 0; k < steps; ++k) {
    const trep::model::RobotState state = plant.state();
    const TaskReference ref = trep::trajectory::evaluate(plan, plant.time_s());
    trep::controller::compute_command(trep::controller::Law::PivsVelocity, model.params, params, state,
                                      plant.base_acceleration_m_s2(), ref, out);
    loop.max_abs_base_x_m = std::max(loop.max_abs_base_x_m, std::abs(state.base_x_m));
    if (plant.time_s() < model.circle.duration_s)
      loop.max_tip_error_m = std::max(loop.max_tip_error_m, out.diag.tip_error.norm());
    meter.begin();
    const auto t0 = Clock::now();
    plant.step_velocity(out.dq_ref, model.control_period_s);
    const auto t1 = Clock::now();
    meter.end();
    step_us.push_back(micros(t1 - t0));
    if (plant.last_torque_limited()) ++loop.limited_periods;
    if ((k & 255) == 0) throw_if_interrupted();
  }
  loop.step_us = summarize(std::move(step_us));
  loop.work = meter.result();
  return loop;
}

struct LawResult {
  Stats ns;
  std::uint64_t allocations = 0;
  double timer_overhead_ns = 0;
  std::size_t distinct_states = 0;
};

// Times `call(input)` over `calls` calls cycling through the inputs, counting heap allocations.
template <class Call>
LawResult time_law(const std::vector<LawInput>& inputs, long calls, Call call) {
  LawResult result;
  result.distinct_states = inputs.size();
  std::vector<double> ns(static_cast<std::size_t>(calls));

  // What one pair of clock reads costs: it is included in every figure below.
  std::vector<double> empty(10000);
  for (double& e : empty) {
    const auto t0 = Clock::now();
    e = std::chrono::duration<double, std::nano>(Clock::now() - t0).count();
  }
  result.timer_overhead_ns = summarize(std::move(empty)).median;

  double sink = 0;
  std::size_t j = 0;
  const std::uint64_t before = trep::bench::allocation_count();
  for (long i = 0; i < calls; ++i) {
    const LawInput& in = inputs[j];
    if (++j == inputs.size()) j = 0;
    const auto t0 = Clock::now();
    sink += call(in);
    const auto t1 = Clock::now();
    ns[static_cast<std::size_t>(i)] = std::chrono::duration<double, std::nano>(t1 - t0).count();
  }
  result.allocations = trep::bench::allocation_count() - before;
  if (!std::isfinite(sink)) throw std::runtime_error("the law produced a non-finite command");
  result.ns = summarize(std::move(ns));
  return result;
}

// Every law through the controller's entry point; pivs_sr with a friction model present (the
// model's coefficients stand in for an identified one: only the cost matters here).
std::vector<std::pair<std::string, LawResult>> run_every_law(const trep::model::TrepModel& model,
                                                             const std::vector<LawInput>& inputs, long calls) {
  using trep::controller::Law;
  trep::controller::LawParams params = trep::controller::law_params(model);
  params.friction.valid = true;
  params.friction.viscous_n_m_s_rad = model.params.joint_friction_n_m_s;
  trep::controller::LawOutput out;
  std::vector<std::pair<std::string, LawResult>> results;
  for (Law law : {Law::Pivs, Law::Pinv, Law::PivsVelocity, Law::Scvs, Law::PivsSr}) {
    results.emplace_back(trep::controller::law_name(law), time_law(inputs, calls, [&](const LawInput& in) {
      trep::controller::compute_command(law, model.params, params, in.state, in.base_ddx_m_s2, in.ref, out);
      return out.tau[0] + out.dq_ref[0];
    }));
  }
  return results;
}


// The lockstep scenario through the launcher

// The plant's lifecycle reports with their DDS source timestamps (the plant's own clock at the
// write): RUNNING goes out right before state 0, STOPPING right after the last step.
class PlantLoopClock {
 public:
  explicit PlantLoopClock(const trep::dds::DdsOptions& dds)
      : participant_("trep_bench_observer", dds),
        reader_(participant_, trep::topics::kLifecycle.name, trep::topics::kLifecycle.reader_profile,
                [this](const trep::ProcessStatus& s, const eprosima::fastdds::dds::SampleInfo& info) {
                  if (s.process() != kPlantParticipant) return;
                  std::lock_guard<std::mutex> lock(mutex_);
                  stamps_ns_.emplace(s.state(), info.source_timestamp.to_ns());
                }) {}

  // RUNNING to STOPPING, if both were seen. The status writer is asynchronous and keeps only the
  // newest status: when FINISHED follows STOPPING within microseconds (a composed run, whose
  // readers acknowledge at once), STOPPING may never be sent. Then RUNNING to FINISHED, an upper
  // bound of the loop (it adds the acknowledgement wait and the summary line), with `to_finished`.
  std::optional<double> loop_wall_s(bool* to_finished = nullptr) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto running = stamps_ns_.find(trep::LifecycleState::LIFECYCLE_RUNNING);
    auto end = stamps_ns_.find(trep::LifecycleState::LIFECYCLE_STOPPING);
    if (to_finished != nullptr) *to_finished = end == stamps_ns_.end();
    if (end == stamps_ns_.end()) end = stamps_ns_.find(trep::LifecycleState::LIFECYCLE_FINISHED);
    if (running == stamps_ns_.end() || end == stamps_ns_.end()) return std::nullopt;
    return static_cast<double>(end->second - running->second) * 1e-9;
  }

 private:
  mutable std::mutex mutex_;
  std::map<trep::LifecycleState, std::int64_t> stamps_ns_;  // the first report of each state
  trep::dds::Participant participant_;
  trep::dds::Reader<trep::ProcessStatus, trep::ProcessStatusPubSubType> reader_;
};

struct LockstepRun {
  std::uint64_t steps = 0;  // the plan's periods: one state, command and step each
  double loop_wall_s = 0;
  bool timed_to_finished = false;  // the loop's end from the FINISHED report (PlantLoopClock::loop_wall_s)
  std::uint64_t viewer_states = 0, viewer_messages = 0;  // what the live view's client decoded (a viewer run)
  double step_us() const { return loop_wall_s * 1e6 / static_cast<double>(steps); }
};

json read_json(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  return json::parse(in);
}

// The scenario's pivs run (trajectory, controller, plant; the logger too if `with_logger`).
// With `base.security_dir`, the graph is --secure with that material (the observer joins as trep_topic).
// What watches a lockstep run live: the live view (--live-view), and Foxglove's Node client
// (tests/tools/live_view/live_view_client.mjs) subscribed to every channel, decoding every sample.
struct Viewer {
  bool live_view = false;
  bool client = false;
};

// `composed`: the launcher's --deployment composed (trajectory, controller, plant and logger as
// components of one container process, intra-process delivery between them).
// The observer matched the plant's lifecycle writer too late (it keeps only the newest status): the
// run went well but was not timed. A short run (composed: ~0.3 s) can be over before a lost
// discovery announcement is repeated (0.5 s, deploy/qos.xml).
struct LoopNotTimed : std::runtime_error {
  using std::runtime_error::runtime_error;
};

LockstepRun run_lockstep_attempt(const fs::path& build_dir, const trep::dds::DdsOptions& base, bool with_logger,
                                 const Viewer& watched_by, bool composed, const std::vector<std::string>& launch_flags) {
  trep::dds::DdsOptions dds = base;
  dds.graph = unique_graph("lockstep");
  trep::TempDir tmp("trep_bench_lockstep");
  PlantLoopClock loop_clock(with_identity(dds, "trep_topic"));
  std::vector<std::string> argv = {(build_dir / "deploy/trep_launch").string(), "--law", "pivs", "--domain",
                                   std::to_string(dds.domain_id), "--graph", dds.graph, "--qos", dds.qos_file, "--out",
                                   tmp.file("out"), "--no-plots", "--log-level", "warn"};
  if (!with_logger) argv.push_back("--no-logger");
  if (composed) argv.insert(argv.end(), {"--deployment", "composed"});
  argv.insert(argv.end(), launch_flags.begin(), launch_flags.end());
  if (!dds.security_dir.empty()) argv.insert(argv.end(), {"--secure", "--security-dir", dds.security_dir});
  std::optional<trep::ChildProcess> viewer;
  if (watched_by.live_view) {
    std::ofstream(tmp.file("live_view.yaml")) << read_text(trep::source_path("deploy/scenario.yaml"))
                                              << "\nlive_view:\n  port: " << kLiveViewBenchPort << "\n";
    argv.insert(argv.end(), {"--config", tmp.file("live_view.yaml"), "--live-view"});
  }
  if (watched_by.client) {
    // It connects while the graph starts (it retries until the server listens) and ends when the server closes.
    std::vector<std::string> client = {"/usr/bin/env", "node", trep::source_path("tests/tools/live_view/live_view_client.mjs"),
                                       "--url", "ws://127.0.0.1:" + std::to_string(kLiveViewBenchPort), "--all",
                                       "--out", tmp.file("viewer.json"), "--connect-timeout", "60"};
    viewer.emplace("live_view_client", client, trep::ChildProcess::Env{}, tmp.file("viewer.out"), tmp.file("viewer.err"));
  }
  trep::ChildProcess launch("trep_launch", argv, {}, tmp.file("launch.out"), tmp.file("launch.err"));
  const int status = wait_child(launch, 600s);
  if (status != 0)
    throw std::runtime_error("trep_launch failed (" + trep::ChildProcess::describe(status) + "): " +
                             tail_lines(read_text(tmp.file("launch.err")), 4));
  LockstepRun run;
  if (viewer) {
    if (const int viewer_status = wait_child(*viewer, 60s); viewer_status != 0)
      throw std::runtime_error("the live view's client failed (" + trep::ChildProcess::describe(viewer_status) +
                               "): " + tail_lines(read_text(tmp.file("viewer.err")), 2));
    const json counts = read_json(tmp.file("viewer.json")).at("counts");
    run.viewer_states = counts.value(trep::topics::kPlantState.name, 0);
    for (const auto& [topic, n] : counts.items()) run.viewer_messages += n.get<std::uint64_t>();
  }
  run.steps = read_json(tmp.file("out/metrics.json")).at("pivs").at("samples").get<std::uint64_t>();
  const std::optional<double> wall = loop_clock.loop_wall_s(&run.timed_to_finished);
  if (!wall) throw LoopNotTimed("the plant's running and stopping (or finished) reports on trep/lifecycle were not both seen");
  run.loop_wall_s = *wall;
  if (run.steps == 0 || run.loop_wall_s <= 0) throw std::runtime_error("implausible lockstep run");
  return run;
}

// One timed run; a run the observer could not time is run again (twice at most), said on stderr.
LockstepRun run_lockstep_once(const fs::path& build_dir, const trep::dds::DdsOptions& base, bool with_logger,
                              const Viewer& watched_by = {}, bool composed = false,
                              const std::vector<std::string>& launch_flags = {}) {
  for (int attempt = 1;; ++attempt) {
    try {
      return run_lockstep_attempt(build_dir, base, with_logger, watched_by, composed, launch_flags);
    } catch (const LoopNotTimed& e) {
      if (attempt == 3) throw;
      progress(std::string(e.what()) + ": the same run again");
    }
  }
}

// The sweep: the same variants one at a time and kSweepJobs at a time

struct SweepRun {
  double wall_s = 0;
  json metrics;  // by variant (the sweep's metrics.json)
};

// One sweep of the scenario (pivs and pinv at two radii, with the logger, as deploy/scenario.yaml
// runs them) through trep_launch; its wall time as a user waits for it.
SweepRun run_sweep_once(const fs::path& build_dir, const trep::dds::DdsOptions& dds, int jobs) {
  trep::TempDir tmp("trep_bench_sweep");
  std::ofstream(tmp.file("sweep.yaml")) << "sweep:\n  law: [pivs, pinv]\n  radius_m: [0.065, 0.07]\n";
  const std::vector<std::string> argv = {(build_dir / "deploy/trep_launch").string(), "--config", tmp.file("sweep.yaml"),
                                         "--bin-dir", build_dir.string(), "--domain", std::to_string(dds.domain_id),
                                         "--graph", unique_graph("sweep"), "--qos", dds.qos_file, "--out", tmp.file("out"),
                                         "--jobs", std::to_string(jobs)};
  const auto t0 = Clock::now();
  trep::ChildProcess launch("trep_launch", argv, {}, tmp.file("launch.out"), tmp.file("launch.err"));
  const int status = wait_child(launch, 1200s);
  SweepRun run;
  run.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (status != 0)
    throw std::runtime_error("trep_launch --jobs " + std::to_string(jobs) + " failed (" + trep::ChildProcess::describe(status) +
                             "): " + tail_lines(read_text(tmp.file("launch.err")), 4));
  run.metrics = read_json(tmp.file("out/metrics.json"));
  if (run.metrics.size() != 4) throw std::runtime_error("the sweep's metrics.json has " + std::to_string(run.metrics.size()) + " of 4 variants");
  return run;
}

// The recorder and its MCAP writer, through their own benches

double run_mcap_once(const fs::path& build_dir, bool quick) {
  const json j = run_json_child("trep_mcap_bench", {(build_dir / "logger/trep_mcap_bench").string(), "--messages",
                                                    quick ? "500000" : "2000000"},
                                300s);
  return j.at("write_mb_s").get<double>();
}

// The highest rate the recorder took without a drop: the flood bench at its 50x target first, then
// at lower multiples until one records everything. `attempts` gets what each try gave.
std::optional<double> run_recorder_once(const fs::path& build_dir, const trep::dds::DdsOptions& dds, bool best_effort,
                                        double seconds, json& attempts) {
  for (const double multiple : {kRecorderTargetMultiple, 35.0, 20.0, 10.0}) {
    std::vector<std::string> argv = {(build_dir / "logger/trep_logger_flood_bench").string(), "--flood-domain",
                                     std::to_string(dds.domain_id), "--qos", dds.qos_file, "--seconds",
                                     std::to_string(seconds), "--multiple", std::to_string(multiple), "--log-level", "warn"};
    if (best_effort) argv.push_back("--best-effort");
    try {
      const json j = run_json_child("trep_logger_flood_bench", argv, 180s, /*nonzero_ok=*/true);
      attempts.push_back({{"multiple", multiple}, {"sent_msg_s", j.at("sent_msg_s")}, {"drops", j.at("drops")}});
      if (j.at("drops").get<std::uint64_t>() == 0) return j.at("sent_msg_s").get<double>();
    } catch (const std::exception& e) {
      throw_if_interrupted();
      attempts.push_back({{"multiple", multiple}, {"error", e.what()}});
    }
  }
  return std::nullopt;
}

// Real time: the sim plant at 1 kHz beside cyclictest

// The scheduling a process runs under, from /proc: the highest policy among its threads (a
// real-time program may set it on its measuring thread only) and its locked memory.
std::string scheduling_of(pid_t pid) {
  const fs::path proc = "/proc/" + std::to_string(pid);
  int best_policy = SCHED_OTHER, best_priority = 0;
  std::error_code ec;
  for (const auto& task : fs::directory_iterator(proc / "task", ec)) {
    const std::string stat = read_text(task.path() / "stat");
    const std::size_t after_comm = stat.rfind(')');
    if (after_comm == std::string::npos) continue;
    std::istringstream fields(stat.substr(after_comm + 2));
    std::vector<std::string> f;
    for (std::string field; fields >> field;) f.push_back(field);
    if (f.size() < 39) continue;
    // Fields 40 (rt_priority) and 41 (policy) of proc(5), counted from field 3 (state).
    const int priority = std::stoi(f[37]), policy = std::stoi(f[38]);
    if (priority > best_priority || (policy != SCHED_OTHER && best_policy == SCHED_OTHER)) {
      best_policy = policy;
      best_priority = priority;
    }
  }
  long locked_kb = 0;
  std::istringstream status(read_text(proc / "status"));
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmLck:", 0) == 0) locked_kb = std::stol(line.substr(6));
  const std::string name = best_policy == SCHED_FIFO ? "SCHED_FIFO " + std::to_string(best_priority)
                           : best_policy == SCHED_RR ? "SCHED_RR " + std::to_string(best_priority)
                                                     : "normal (SCHED_OTHER)";
  return name + (locked_kb > 0 ? ", memory locked (" + std::to_string(locked_kb) + " kB)" : ", memory not locked");
}

// The children of `parent` by command name (/proc/<pid>/comm).
std::map<std::string, pid_t> children_of(pid_t parent) {
  std::map<std::string, pid_t> children;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator("/proc", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string stat = read_text(entry.path() / "stat");
    const std::size_t after_comm = stat.rfind(')');
    if (after_comm == std::string::npos) continue;
    std::istringstream fields(stat.substr(after_comm + 2));
    std::string state;
    pid_t ppid = 0;
    if (!(fields >> state >> ppid) || ppid != parent) continue;
    std::string comm = read_text(entry.path() / "comm");
    if (!comm.empty() && comm.back() == '\n') comm.pop_back();
    children[comm] = static_cast<pid_t>(std::stol(name));
  }
  return children;
}

// One law's real-time run, from its log and metrics.
struct RealtimeLaw {
  Stats jitter_us;  // |interval - period| between the plant's consecutive states (DDS source timestamps)
  std::uint64_t periods = 0, late_periods = 0;
  std::uint64_t late_in_first_second = 0;  // of late_periods: the start-up (the controller's first answers)
  double late_fraction = 0;
  std::optional<double> safe_stop_t_s;
};

struct RealtimeRun {
  std::vector<std::pair<std::string, RealtimeLaw>> laws;  // in run order
  trep::bench::Percentiles cyclictest_us;
  json scheduling = json::object();
};

// A real-time run's figures from its log (every state's source timestamp and late-command count)
// and its metrics.
RealtimeLaw realtime_law_of(const std::string& log_file, const json& metrics, double period_s) {
  // Each state's publication time and the plant's count of late commands so far, in seq order.
  std::map<std::uint64_t, std::pair<std::int64_t, std::uint64_t>> states;
  trep::PlantStatePubSubType state_type;
  trep::PlantState state;
  trep::mcap::read_file(log_file, [&](const trep::mcap::Channel& c, const trep::mcap::Message& m) {
    if (c.topic != trep::topics::kPlantState.name) return;
    eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(m.data.size()));
    std::copy(m.data.begin(), m.data.end(), payload.data);
    payload.length = static_cast<std::uint32_t>(m.data.size());
    if (!state_type.deserialize(&payload, &state)) throw std::runtime_error(log_file + ": a state does not decode");
    states[state.seq()] = {static_cast<std::int64_t>(m.publish_time_ns), state.late_commands()};
  });
  if (states.size() < 2) throw std::runtime_error(log_file + ": fewer than 2 states");
  RealtimeLaw run;
  std::vector<std::int64_t> published_ns;
  for (const auto& [seq, s] : states) published_ns.push_back(s.first);
  const auto after_1s = states.lower_bound(static_cast<std::uint64_t>(std::lround(1.0 / period_s)));
  run.late_in_first_second = after_1s == states.end() ? states.rbegin()->second.second : after_1s->second.second;
  std::vector<double> jitter_us;
  jitter_us.reserve(published_ns.size());
  for (std::size_t k = 1; k < published_ns.size(); ++k)
    jitter_us.push_back(std::abs(static_cast<double>(published_ns[k] - published_ns[k - 1]) * 1e-3 - period_s * 1e6));
  run.jitter_us = summarize(std::move(jitter_us));
  run.periods = metrics.at("samples").get<std::uint64_t>();
  run.late_periods = metrics.value("late_periods", std::uint64_t{0});
  run.late_fraction = static_cast<double>(run.late_periods) / static_cast<double>(std::max<std::uint64_t>(run.periods, 1));
  if (metrics.contains("safe_stop_t_s")) run.safe_stop_t_s = metrics.at("safe_stop_t_s").get<double>();
  return run;
}

// The laws one after the other in one launcher run (pivs first: pivs_sr's friction is identified
// from its log), each for `seconds`, with cyclictest over the whole launch.
RealtimeRun run_realtime_once(const fs::path& build_dir, const trep::dds::DdsOptions& base, double seconds,
                              double period_s, int rt_priority, bool loaded, const std::vector<std::string>& laws) {
  trep::dds::DdsOptions dds = base;
  dds.graph = unique_graph("realtime");
  trep::TempDir tmp("trep_bench_realtime");
  const trep::bench::CirclePlan plan = trep::bench::circle_plan(seconds);
  std::ofstream(tmp.file("plan.yaml")) << plan.yaml;
  // The scenario's graph with its logger (whose log has every state's source timestamp), in real time.
  {
    std::ofstream config(tmp.file("deploy.yaml"));
    config << "model: model/trep_r.yaml\nqos: " << dds.qos_file << "\nclock: realtime\nrt_priority: " << rt_priority
           << "\nplant: sim\noutput_dir: " << tmp.path() << "\ntrajectory: {plan: " << tmp.file("plan.yaml")
           << "}\nlogger: {enabled: true}\nplots: false\nrun_timeout_s: " << plan.duration_s * 3 + 60 << "\nruns:\n";
    for (const std::string& law : laws)
      config << "  - law: " << law << "\n    allow_safe_stop: true\n" << (law == "pivs_sr" ? "    friction: identified\n" : "");
    if (std::find(laws.begin(), laws.end(), "pivs_sr") != laws.end()) config << "friction_identification: {from_run: pivs}\n";
  }
  const double launch_s = static_cast<double>(laws.size()) * (plan.duration_s + 10);
  std::optional<trep::ChildProcess> stress;
  if (loaded) {
    if (access("/usr/bin/stress-ng", X_OK) != 0) throw std::runtime_error("stress-ng is not installed (scripts/setup.sh)");
    stress.emplace("stress-ng",
                   std::vector<std::string>{"/usr/bin/stress-ng", "--cpu", "1", "--timeout",
                                            std::to_string(static_cast<int>(launch_s * 3 + 60)) + "s", "--quiet"},
                   trep::ChildProcess::Env{}, tmp.file("stress.out"), tmp.file("stress.err"));
  }
  if (access(trep::bench::kCyclictest, X_OK) != 0) throw std::runtime_error("cyclictest is not installed (rt-tests, scripts/setup.sh)");
  trep::ChildProcess cyclictest("cyclictest",
                                trep::bench::cyclictest_argv(static_cast<long>(launch_s * 1000), tmp.file("cyclictest.txt")),
                                {}, tmp.file("cyclictest.out"), tmp.file("cyclictest.err"));
  trep::ChildProcess launch("trep_launch",
                            {(build_dir / "deploy/trep_launch").string(), "--config", tmp.file("deploy.yaml"), "--bin-dir",
                             build_dir.string(), "--domain", std::to_string(dds.domain_id), "--graph", dds.graph,
                             "--log-level", "warn"},
                            {}, tmp.file("launch.out"), tmp.file("launch.err"));
  RealtimeRun run;
  // The scheduling is read once the loop runs (the plant sets it before its first DDS thread).
  std::optional<Clock::time_point> plant_seen;
  const auto deadline = Clock::now() + std::chrono::seconds(static_cast<long>(launch_s * 3 + 120));
  std::optional<int> status;
  while (!(status = launch.poll())) {
    if (trep::Shutdown::wait_for(200ms)) {
      launch.stop(5000ms);
      throw std::runtime_error("interrupted");
    }
    if (Clock::now() > deadline) {
      launch.stop(5000ms);
      throw std::runtime_error("the real-time run did not finish in time");
    }
    if (run.scheduling.empty()) {
      const std::map<std::string, pid_t> children = children_of(launch.pid());
      if (children.count(kPlantParticipant) && !plant_seen) plant_seen = Clock::now();
      if (plant_seen && Clock::now() - *plant_seen > 1s) {
        for (const char* process : {kPlantParticipant, trep::dds::kControllerParticipant})
          if (children.count(process)) run.scheduling[process] = scheduling_of(children.at(process));
        run.scheduling["cyclictest"] = scheduling_of(cyclictest.pid());
      }
    }
  }
  if (*status != 0)
    throw std::runtime_error("trep_launch failed (" + trep::ChildProcess::describe(*status) + "): " +
                             tail_lines(read_text(tmp.file("launch.err")), 4));
  // cyclictest's loop count is the launch's estimate: it is stopped with the launch (on SIGTERM it
  // still writes its histogram).
  cyclictest.stop(3000ms);
  if (stress) stress->stop(3000ms);
  const std::optional<trep::bench::Percentiles> cyclic = trep::bench::read_cyclictest_histogram(tmp.file("cyclictest.txt"));
  if (!cyclic)
    throw std::runtime_error("no cyclictest histogram: " + tail_lines(read_text(tmp.file("cyclictest.err")), 2));
  run.cyclictest_us = *cyclic;

  const json metrics = read_json(tmp.file("metrics.json"));
  for (const std::string& law : laws) run.laws.emplace_back(law, realtime_law_of(tmp.file(law + ".mcap"), metrics.at(law), period_s));
  return run;
}

// The run

json machine_json() {
  json m;
  m["cores"] = std::thread::hardware_concurrency();
  std::string cpu_model = "unknown";
  std::istringstream cpuinfo(read_text("/proc/cpuinfo"));
  for (std::string line; std::getline(cpuinfo, line);)
    if (line.rfind("model name", 0) == 0 && line.find(':') != std::string::npos) {
      cpu_model = line.substr(line.find(':') + 2);
      break;
    }
  m["cpu_model"] = cpu_model;
  utsname u{};
  m["kernel"] = uname(&u) == 0 ? std::string(u.sysname) + " " + u.release + " " + u.version : "unknown";
  return m;
}

json load_average() {
  double load[3] = {NAN, NAN, NAN};
  if (getloadavg(load, 3) != 3) return nullptr;
  return {load[0], load[1], load[2]};
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return text;
}

// The in-process parts of one repetition.
struct LocalRun {
  Stats plant_step_us, plant_velocity_step_us;
  double plant_allocations_per_step = 0, plant_velocity_allocations_per_step = 0;
  double plant_realizations_per_step = 0, plant_velocity_realizations_per_step = 0;
  std::vector<std::pair<std::string, LawResult>> laws;
  const LawResult& law(const std::string& name) const {
    for (const auto& [n, r] : laws)
      if (n == name) return r;
    throw std::logic_error("no law " + name);
  }
};

// Every leaf figure (an object with a "target") under `node`, as (path, figure).
void collect_figures(const json& node, const std::string& path, std::vector<std::pair<std::string, const json*>>& out) {
  if (!node.is_object()) return;
  if (node.contains("target")) {
    out.emplace_back(path, &node);
    return;
  }
  for (auto it = node.begin(); it != node.end(); ++it)
    collect_figures(it.value(), path.empty() ? it.key() : path + "." + it.key(), out);
}

std::string number_text(const json& v) {
  if (!v.is_number()) return "-";
  char text[32];
  const double x = v.get<double>();
  std::snprintf(text, sizeof text, std::abs(x) >= 1000 || x == std::floor(x) ? "%.0f" : std::abs(x) >= 10 ? "%.1f" : "%.3g", x);
  return text;
}

void print_figures(const json& figures) {
  std::vector<std::pair<std::string, const json*>> all;
  collect_figures(figures, "", all);
  std::printf("\n%-42s %-50s %s\n", "figure", "median of the repetitions (min..max)", "target: verdict");
  for (const auto& [path, f] : all) {
    std::string value;
    if (f->contains("error")) {
      value = "ERROR: " + f->at("error").get<std::string>();
    } else if (f->contains("value")) {
      value = number_text(f->at("value"));
      if (f->at("min") != f->at("max")) value += " (" + number_text(f->at("min")) + ".." + number_text(f->at("max")) + ")";
      value += " " + f->at("unit").get<std::string>();
    } else {
      for (const char* key : {"p50", "p99", "mean", "max"}) {
        if (!f->contains(key)) continue;
        value += std::string(value.empty() ? "" : ", ") + key + " " + number_text(f->at(key));
        if (f->contains("spread_min_max")) {
          const json& s = f->at("spread_min_max").at(key);
          if (s[0] != s[1]) value += " (" + number_text(s[0]) + ".." + number_text(s[1]) + ")";
        }
      }
      if (f->contains("unit")) value += " " + f->at("unit").get<std::string>();
    }
    const json& pass = f->at("pass");
    const std::string verdict = pass.is_null() ? "-" : pass.get<bool>() ? "pass" : "MISSED";
    std::printf("%-42s %-50s %s: %s\n", path.c_str(), value.c_str(), f->at("target").get<std::string>().c_str(),
                verdict.c_str());
  }
}

int run_bench(const BenchOptions& options, const trep::CommonOptions& common) {
  const trep::dds::DdsOptions dds = common.dds();
  if (dds.domain_id + kDomainsUsed - 1 > 232)
    throw std::runtime_error("--domain: the bench uses " + std::to_string(kDomainsUsed) + " domains from it on, so at most " +
                             std::to_string(233 - kDomainsUsed));
  auto domain = [&](int offset) {
    trep::dds::DdsOptions d = dds;
    d.domain_id = dds.domain_id + offset;
    return d;
  };
  const fs::path self = fs::canonical("/proc/self/exe");
  const fs::path build_dir = self.parent_path().parent_path();
  for (const char* program : {"deploy/trep_launch", "logger/trep_mcap_bench", "logger/trep_logger_flood_bench",
                              "bench/trep_bridge_bench"})
    if (access((build_dir / program).c_str(), X_OK) != 0)
      throw std::runtime_error("not built: " + (build_dir / program).string() + " (cmake --build build --target trep_bench)");
  const trep::model::TrepModel model = trep::model::load_model(common.model_path());
  const int reps = options.repetitions;
  const auto started = Clock::now();

  json out;
  out["bench"] = {{"command", options.command_line},
                  {"started_utc", utc_now()},
                  {"quick", options.quick},
                  {"repetitions", reps},
                  {"domains", {dds.domain_id, dds.domain_id + kDomainsUsed - 1}},
                  {"pass", "null: the figure has no target"}};
  json machine = machine_json();
  machine["load_average_at_start"] = load_average();
  json figures;

  // Each repetition measures the budget's parts and the lockstep runs next to each other, so that
  // the machine's load (shared, it changes) touches them alike; the ping-pong variants side by side.
  // The first repetition's in-process parts run before any DDS thread exists: their allocation
  // counts (global, every thread) see only the timed loops, and are the ones reported.
  std::vector<LocalRun> local;
  struct Variant {
    Delivery delivery;
    bool logger_role;
    std::vector<Stats> rtt_us;
    std::vector<double> resends;
  };
  std::vector<Variant> variants = {{Delivery::Reliable, false, {}, {}},
                                   {Delivery::BestEffort, false, {}, {}},
                                   {Delivery::Reliable, true, {}, {}},
                                   {Delivery::BestEffort, true, {}, {}},
                                   {Delivery::BestEffortLoop, true, {}, {}}};
  std::size_t sample_bytes = 0;
  std::vector<LockstepRun> lockstep[2];  // logger off, on
  std::vector<LockstepRun> lockstep_best_effort[2];  // the same runs, --lockstep-transport best_effort
  std::vector<LockstepRun> lockstep_one_core[2];     // and with --cpus: the whole graph on one core
  std::vector<LockstepRun> composed[2];  // the same runs, composed: logger off, on
  std::optional<std::string> pingpong_error, lockstep_error, security_error, composed_error;
  // DDS Security's cost: the reliable ping-pong and the lockstep run with the logger, secure, next
  // to the plain ones of the same repetition (material made once, by the repo's script).
  std::vector<Stats> secure_rtt_us;
  std::vector<LockstepRun> secure_lockstep;
  std::optional<trep::TempDir> security_material;
  if (options.wants("security")) {
    security_material.emplace("trep_bench_security");
    trep::ChildProcess script("make_security", {trep::source_path("deploy/security/make_security.sh"),
                                                security_material->path()}, {}, security_material->file("script.out"),
                              security_material->file("script.err"));
    if (const int status = wait_child(script, 120s); status != 0)
      security_error = "deploy/security/make_security.sh failed: " + read_text(security_material->file("script.err"));
  }
  auto secure = [&](trep::dds::DdsOptions d) {
    d.security_dir = security_material->path();
    return d;
  };
  auto failure = [](const std::exception& e) {
    throw_if_interrupted();
    progress(e.what());
    return std::string(e.what());
  };
  // The bridge's loop once, before any DDS thread exists (its allocation count sees only the loop).
  std::optional<BridgeLoop> bridge_loop;
  std::optional<std::string> bridge_loop_error;
  if (options.wants("bridge")) {
    progress("the hardware bridge's loop in this process, against the paced emulated robot");
    try {
      bridge_loop = run_bridge_loop(model, build_dir, dds.domain_id + 4, kBridgeLoopPeriods);
    } catch (const std::exception& e) {
      bridge_loop_error = failure(e);
    }
  }
  for (int r = 0; r < reps; ++r) {
    const std::string of = ", repetition " + std::to_string(r + 1) + " of " + std::to_string(reps);
    if (options.wants("plant") || options.wants("law")) {
      progress("plant and laws" + of);
      LocalRun run;
      const ClosedLoop loop = run_closed_loop(model);
      const VelocityLoop velocity = run_velocity_loop(model);
      run.plant_step_us = loop.step_us;
      run.plant_velocity_step_us = velocity.step_us;
      run.plant_allocations_per_step = static_cast<double>(loop.work.allocations) / static_cast<double>(loop.step_us.n);
      run.plant_velocity_allocations_per_step =
          static_cast<double>(velocity.work.allocations) / static_cast<double>(velocity.step_us.n);
      run.plant_realizations_per_step = loop.work.realizations_per_period;
      run.plant_velocity_realizations_per_step = velocity.work.realizations_per_period;
      run.laws = run_every_law(model, loop.inputs, options.law_calls);
      local.push_back(std::move(run));
    }
    if (options.wants("pingpong") && !pingpong_error) {
      progress("DDS ping-pong (5 variants)" + of);
      try {
        for (Variant& v : variants) {
          const PingPongRun run = run_pingpong_once(options, domain(0), v.delivery, v.logger_role, self.string());
          v.rtt_us.push_back(run.rtt_us);
          v.resends.push_back(static_cast<double>(run.resends));
          sample_bytes = run.sample_bytes;
        }
      } catch (const std::exception& e) {
        pingpong_error = failure(e);
      }
    }
    if (options.wants("security") && !security_error) {
      progress("DDS Security: secure reliable ping-pong and lockstep scenario (logger on)" + of);
      try {
        secure_rtt_us.push_back(run_pingpong_once(options, secure(domain(0)), Delivery::Reliable, false, self.string()).rtt_us);
        secure_lockstep.push_back(run_lockstep_once(build_dir, secure(domain(1)), true));
      } catch (const std::exception& e) {
        security_error = failure(e);
      }
    }
    if (options.wants("lockstep") && !lockstep_error) {
      try {
        // The two transports next to each other, so the machine's load touches them alike.
        for (const bool with_logger : {false, true}) {
          progress(std::string("lockstep scenario (pivs) through trep_launch, reliable, best-effort, best-effort on one core, logger ") +
                   (with_logger ? "on" : "off") + of);
          lockstep[with_logger].push_back(run_lockstep_once(build_dir, domain(1), with_logger));
          lockstep_best_effort[with_logger].push_back(
              run_lockstep_once(build_dir, domain(1), with_logger, {}, false, {"--lockstep-transport", "best_effort"}));
          lockstep_one_core[with_logger].push_back(run_lockstep_once(
              build_dir, domain(1), with_logger, {}, false,
              {"--lockstep-transport", "best_effort", "--cpus", std::to_string(trep::allowed_cpus().front())}));
        }
      } catch (const std::exception& e) {
        lockstep_error = failure(e);
      }
    }
    if (options.wants("composed") && !composed_error) {
      try {
        for (const bool with_logger : {false, true}) {
          progress(std::string("composed lockstep scenario (pivs, one container process) through trep_launch, logger ") +
                   (with_logger ? "on" : "off") + of);
          composed[with_logger].push_back(run_lockstep_once(build_dir, domain(1), with_logger, {}, true));
        }
      } catch (const std::exception& e) {
        composed_error = failure(e);
      }
    }
  }

  if (!local.empty()) {
    std::vector<Stats> torque, velocity, pivs;
    std::vector<double> plant_alloc, velocity_alloc, law_alloc;
    for (const LocalRun& run : local) {
      torque.push_back(run.plant_step_us);
      velocity.push_back(run.plant_velocity_step_us);
      pivs.push_back(run.law("pivs").ns);
    }
    plant_alloc.push_back(local.front().plant_allocations_per_step);
    velocity_alloc.push_back(local.front().plant_velocity_allocations_per_step);
    double worst = 0;
    for (const auto& [name, r] : local.front().laws)
      worst = std::max(worst, static_cast<double>(r.allocations) / static_cast<double>(options.law_calls));
    law_alloc.push_back(worst);
    const std::string period = std::to_string(static_cast<int>(model.control_period_s * 1e3)) + " ms";
    figures["plant_step_us"]["torque"] = stats_figure(
        p50_p99_mean(torque), "us", std::nullopt, Target::none(), "p50",
        "SimbodyPlant::step of one " + period + " period in the pivs closed loop (the scenario's 4 s), alone; " +
            number_text(local.front().plant_realizations_per_step) + " integrator realizations per step");
    figures["plant_step_us"]["velocity"] = stats_figure(
        p50_p99_mean(velocity), "us", std::nullopt,
        Target::at_most(0.3 * model.control_period_s * 1e6, "30 % of the period, the joint rate servo's target"), "p99",
        "SimbodyPlant::step_velocity (joint rate servo) in the pivs_velocity closed loop, alone; " +
            number_text(local.front().plant_velocity_realizations_per_step) + " integrator realizations per step");
    figures["controller_step_us"] = stats_figure(
        p50_p99_mean(pivs, 1e-3), "us", std::nullopt, Target::at_most(2.0, "every law, README"), "p50",
        "the pivs law through compute_command over the scenario's states, " + std::to_string(options.law_calls) +
            " calls; two clock reads (~" + number_text(local.front().law("pivs").timer_overhead_ns) + " ns) included");
    json by_law = json::object();
    for (const auto& law : local.front().laws) by_law[law.first] = nullptr;
    for (auto it = by_law.begin(); it != by_law.end(); ++it) {
      std::vector<Stats> s;
      for (const LocalRun& run : local) s.push_back(run.law(it.key()).ns);
      it.value() = stats_figure(p50_p99_mean(s, 1e-3), "us", std::nullopt, Target::at_most(2.0, "every law, README"),
                                "p50", "compute_command(" + it.key() + ")");
    }
    figures["controller_step_us_by_law"] = by_law;
    figures["allocations_per_step"]["controller"] = scalar_figure(
        spread_of(law_alloc), "allocations", std::nullopt, Target::at_most(0, "none per period, issue 12"),
        "heap allocations per call of the law that allocates most (every law through compute_command; the first "
        "repetition, before any DDS thread exists)");
    figures["allocations_per_step"]["plant_torque"] = scalar_figure(
        spread_of(plant_alloc), "allocations", std::nullopt, Target::below(156, "reduced from 156, issue 12"),
        "heap allocations per SimbodyPlant::step (inside Simbody; the first repetition)");
    figures["allocations_per_step"]["plant_velocity"] = scalar_figure(
        spread_of(velocity_alloc), "allocations", std::nullopt, Target::below(1540, "reduced from 1540, issue 12"),
        "heap allocations per SimbodyPlant::step_velocity (inside Simbody; the first repetition)");
  }

  if (options.wants("pingpong")) {
    if (pingpong_error) {
      figures["raw_pingpong_rtt_us"] = failed_figure(*pingpong_error, Target::none());
    } else {
      const std::string how = "state -> command -> state, each written from the other side's reader listener (as in "
                              "lockstep), trep/plant/state (" + std::to_string(sample_bytes) +
                              " B) and trep/controller/command with the graph's QoS profiles";
      for (const Variant& v : variants) {
        const std::string node = v.logger_role ? "loop_rtt_us" : "raw_pingpong_rtt_us";
        figures[node][delivery_name(v.delivery)] = stats_figure(
            p50_p99_mean(v.rtt_us), "us", v.logger_role, Target::none(), "p50",
            how + (v.logger_role ? "; a logger-role participant also reads state and command (the state writer's "
                                   "matched readers of a run with the logger: controller and logger)"
                                 : "; the state writer's only reader is the controller's (a run without the logger)") +
                (v.delivery == Delivery::Reliable ? ""
                 : std::string(v.delivery == Delivery::BestEffort ? "; best-effort readers"
                                                                  : "; the loop's readers best-effort, the logger's reliable") +
                       " (resends after a loss: " + number_text(spread_of(v.resends).max) + " at most)"));
      }
      for (const Delivery d : {Delivery::Reliable, Delivery::BestEffort}) {
        const Variant& raw = variants[d == Delivery::Reliable ? 0 : 1];
        const Variant& loop = variants[d == Delivery::Reliable ? 2 : 3];
        std::vector<double> ratio;
        for (std::size_t i = 0; i < raw.rtt_us.size(); ++i) ratio.push_back(loop.rtt_us[i].mean / raw.rtt_us[i].mean);
        figures["loop_rtt_ratio"][delivery_name(d)] = scalar_figure(
            spread_of(ratio), "", true, Target::none(),
            "loop_rtt_us / raw_pingpong_rtt_us, means of the same repetition: what the logger's reader adds to a round trip");
      }
    }
  }

  // The lockstep runs' step time and real-time factor, logger off and on, into `step_name` and `rtf_name`.
  const auto lockstep_figures = [&](const std::vector<LockstepRun> (&runs)[2], const std::optional<std::string>& error,
                                    const std::string& step_name, const std::string& rtf_name, const std::string& how_prefix,
                                    const Target& rtf_target) {
    if (error) {
      figures[step_name] = failed_figure(*error, Target::none());
      figures[rtf_name] = failed_figure(*error, rtf_target);
      return;
    }
    for (const bool with_logger : {false, true}) {
      const char* key = with_logger ? "logger_on" : "logger_off";
      std::vector<double> step, rtf;
      for (const LockstepRun& run : runs[with_logger]) {
        step.push_back(run.step_us());
        rtf.push_back(static_cast<double>(run.steps) * model.control_period_s / run.loop_wall_s);
      }
      const auto to_finished = std::count_if(runs[with_logger].begin(), runs[with_logger].end(),
                                             [](const LockstepRun& run) { return run.timed_to_finished; });
      const std::string how = how_prefix + "the plant's loop wall time (its running to stopping reports on trep/lifecycle, "
                              "DDS source timestamps) / the run's " + std::to_string(runs[with_logger].front().steps) +
                              " periods (metrics.json)" +
                              (to_finished > 0 ? "; " + std::to_string(to_finished) + " of " +
                                                     std::to_string(runs[with_logger].size()) +
                                                     " runs timed to the finished report (their stopping report was "
                                                     "replaced before it was sent): an upper bound"
                                               : std::string());
      figures[step_name][key] = scalar_figure(spread_of(step), "us", with_logger, Target::none(), how);
      figures[rtf_name][key] =
          scalar_figure(spread_of(rtf), "", with_logger, rtf_target, "simulated time / the plant's loop wall time");
    }
  };
  if (options.wants("lockstep")) {
    lockstep_figures(lockstep, lockstep_error, "lockstep_step_us", "lockstep_rtf", "the reliable loop (the default): ",
                     Target::none());
    lockstep_figures(lockstep_best_effort, lockstep_error, "lockstep_best_effort_step_us", "lockstep_best_effort_rtf",
                     "--lockstep-transport best_effort (the loop's readers best-effort, resend by seq; the logger's and "
                     "the launcher's readers reliable): ",
                     Target::at_least(10, "issue 12, the faster lockstep transport of its part 2"));
    lockstep_figures(lockstep_one_core, lockstep_error, "lockstep_one_core_step_us", "lockstep_one_core_rtf",
                     "--lockstep-transport best_effort --cpus N (the launcher and every process of the graph on one core, "
                     "the first this bench may use): ",
                     Target::at_least(10, "issue 12, the faster lockstep of its part 2"));
  }
  if (options.wants("composed"))
    lockstep_figures(composed, composed_error, "composed_lockstep_step_us", "composed_lockstep_rtf",
                     "--deployment composed (trajectory, controller, plant and, logger_on, the logger in one trep_composed "
                     "process): ",
                     Target::at_least(kComposedRtfTarget, "issue 12, part 3"));
  const auto all_reps = [&](std::size_t n) { return n == static_cast<std::size_t>(reps); };
  if (all_reps(local.size()) && all_reps(variants[0].rtt_us.size()) && all_reps(variants[2].rtt_us.size()) &&
      all_reps(lockstep[0].size()) && all_reps(lockstep[1].size())) {
    for (const bool with_logger : {false, true}) {
      // Means throughout: the step is one (loop wall / periods). Pairs figures of the same repetition.
      const Variant& pingpong = variants[with_logger ? 2 : 0];
      std::vector<double> ratio;
      for (int r = 0; r < reps; ++r) {
        const double budget_us = pingpong.rtt_us[r].mean + local[r].plant_step_us.mean + local[r].law("pivs").ns.mean * 1e-3;
        ratio.push_back(lockstep[with_logger][r].step_us() / budget_us);
      }
      figures["lockstep_budget_ratio"][with_logger ? "logger_on" : "logger_off"] = scalar_figure(
          spread_of(ratio), "", with_logger, Target::at_most(1.3, "issue 12"),
          std::string("lockstep_step_us / (reliable ping-pong + plant step + law), means; the ping-pong with the same "
                      "matched state readers: ") + (with_logger ? "loop_rtt_us" : "raw_pingpong_rtt_us"));
    }
  }

  if (options.wants("security")) {
    if (security_error) {
      figures["secure_pingpong_rtt_us"] = failed_figure(*security_error, Target::none());
    } else {
      figures["secure_pingpong_rtt_us"] = stats_figure(
          p50_p99_mean(secure_rtt_us), "us", false, Target::none(), "p50",
          "the reliable listener ping-pong (raw_pingpong_rtt_us's) with DDS Security: authenticated, access "
          "controlled, command and state submessages signed (deploy/security/make_security.sh)");
      std::vector<double> step;
      for (const LockstepRun& run : secure_lockstep) step.push_back(run.step_us());
      figures["secure_lockstep_step_us"]["secure"] = scalar_figure(
          spread_of(step), "us", true, Target::none(), "lockstep_step_us.logger_on's measure, launched with --secure");
      if (lockstep[1].size() == secure_lockstep.size()) {
        std::vector<double> ratio;
        for (std::size_t r = 0; r < secure_lockstep.size(); ++r)
          ratio.push_back(secure_lockstep[r].step_us() / lockstep[1][r].step_us());
        figures["secure_lockstep_step_us"]["ratio"] = scalar_figure(
            spread_of(ratio), "", true, Target::none(), "secure / plain step (logger on), pairs of the same repetition");
      }
      if (variants[0].rtt_us.size() == secure_rtt_us.size()) {
        std::vector<double> ratio;
        for (std::size_t r = 0; r < secure_rtt_us.size(); ++r) ratio.push_back(secure_rtt_us[r].mean / variants[0].rtt_us[r].mean);
        figures["secure_pingpong_rtt_ratio"] = scalar_figure(
            spread_of(ratio), "", false, Target::none(), "secure / plain reliable ping-pong, means of the same repetition");
      }
    }
  }
  if (options.wants("mcap")) {
    measured(figures, {"mcap_writer_mb_s"}, Target::none(), [&] {
      std::vector<double> mb_s;
      for (int r = 0; r < reps; ++r) {
        progress("MCAP writer (trep_mcap_bench), repetition " + std::to_string(r + 1) + " of " + std::to_string(reps));
        mb_s.push_back(run_mcap_once(build_dir, options.quick));
      }
      figures["mcap_writer_mb_s"] = scalar_figure(
          spread_of(mb_s), "MB/s", std::nullopt, Target::none(),
          "trep_mcap_bench: 200 B PlantState-like messages into zstd (level 1) chunks of 1 MiB, payload MB/s");
    });
  }

  if (options.wants("recorder")) {
    const Target target = Target::at_least(kRecorderTargetMultiple * kScenarioRate_msg_s,
                                           "50x the scenario's 3000 msg/s, trep_logger_flood_bench's target");
    for (const bool best_effort : {false, true}) {
      const char* key = best_effort ? "best_effort" : "reliable";
      measured(figures, {"recorder_max_msg_s", key}, target, [&] {
        std::vector<double> rate;
        json attempts = json::array();
        for (int r = 0; r < reps; ++r) {
          progress(std::string("recorder flood (trep_logger_flood_bench), ") + key + ", repetition " +
                   std::to_string(r + 1) + " of " + std::to_string(reps));
          if (const std::optional<double> msg_s =
                  run_recorder_once(build_dir, domain(2), best_effort, options.quick ? 2.0 : 5.0, attempts))
            rate.push_back(*msg_s);
        }
        if (rate.empty()) throw std::runtime_error("no flood was recorded without a drop: " + attempts.dump());
        json f = scalar_figure(spread_of(rate), "msg/s", true, target,
                               std::string("the highest state-topic flood rate a ") + key +
                                   " trep_logger recorded without a drop (asked for 50x, then 35x, 20x, 10x)");
        f["attempts"] = attempts;
        figures["recorder_max_msg_s"][key] = f;
      });
    }
  }

  if (options.wants("realtime")) {
    for (const bool loaded : {false, true}) {
      const char* key = loaded ? "one_core_loaded" : "quiet";
      // Quiet: every law (issue 12's target holds for each); loaded: pivs, to show the degradation.
      const std::vector<std::string> laws = loaded ? std::vector<std::string>{"pivs"} : options.rt_laws;
      measured(figures, {"rt_jitter_us", key}, Target::none(), [&] {
        progress(std::string("real time: sim plant at 1 kHz for ") + number_text(options.rt_seconds) + " s per law (" +
                 fmt::format("{}", fmt::join(laws, ", ")) + ") beside cyclictest, " + (loaded ? "one core loaded by stress-ng" : "quiet"));
        const RealtimeRun run = run_realtime_once(build_dir, domain(3), options.rt_seconds, model.control_period_s,
                                                  options.rt_priority, loaded, laws);
        auto one = [](double v) { return Spread{1, v, v, v}; };
        const std::string where = loaded ? "; with `stress-ng --cpu 1` beside it"
                                         : "; no stress-ng (the machine's own load: machine.load_average_*)";
        const Target jitter_target =
            loaded ? Target::none() : Target::at_most(2 * run.cyclictest_us.p99, "2x cyclictest's p99 in the same run, issue 12");
        const Target late_target = loaded ? Target::none() : Target::at_most(0.005, "0.5 % with SCHED_FIFO for every law, issue 12");
        auto jitter_figure = [&](const std::string& law, const RealtimeLaw& r) {
          return stats_figure({{"p50", one(r.jitter_us.median)}, {"p99", one(r.jitter_us.p99)}, {"max", one(r.jitter_us.max)}},
                              "us", true, jitter_target, "p99",
                              "|interval - period| between the sim plant's consecutive states (source timestamps in the "
                              "logger's log), " + law + ", " + std::to_string(r.periods) + " periods" + where);
        };
        auto late_figure = [&](const RealtimeLaw& r) {
          return scalar_figure(
              one(r.late_fraction), "", true, late_target,
              "periods that held the previous command (metrics.json late_periods " + std::to_string(r.late_periods) + " / " +
                  std::to_string(r.periods) + "; " + std::to_string(r.late_in_first_second) + " of them in the first second)" +
                  where + (r.safe_stop_t_s ? "; the plant's safe stop latched at t = " + number_text(*r.safe_stop_t_s) + " s" : ""));
        };
        // The headline figures are the first law's (pivs), as before the per-law runs.
        figures["rt_jitter_us"][key] = jitter_figure(run.laws.front().first, run.laws.front().second);
        figures["rt_late_fraction"][key] = late_figure(run.laws.front().second);
        if (!loaded) {
          for (const auto& [law, r] : run.laws) {
            figures["rt_jitter_us_by_law"][law] = jitter_figure(law, r);
            figures["rt_late_fraction_by_law"][law] = late_figure(r);
          }
        }
        figures["cyclictest_us"][key] = stats_figure(
            {{"p50", one(run.cyclictest_us.p50)}, {"p99", one(run.cyclictest_us.p99)}, {"max", one(run.cyclictest_us.max)}},
            "us", std::nullopt, Target::none(), "p99",
            "cyclictest -p 90 -m -i 1000 wake-up latency, over the same runs" + where);
        figures["rt_scheduling"][key] = run.scheduling;
      });
    }
  }

  if (options.wants("sweep")) {
    measured(figures, {"sweep_speedup"}, Target::at_least(kSweepSpeedupTarget, "issue 12, part 4"), [&] {
      // --quick: one repetition (each is two sweeps of four scenario runs).
      const int sweep_reps = options.quick ? 1 : reps;
      std::vector<double> sequential_s, parallel_s, ratio;
      for (int r = 0; r < sweep_reps; ++r) {
        progress("sweep of 4 variants, --jobs 1 then --jobs " + std::to_string(kSweepJobs) + ", repetition " +
                 std::to_string(r + 1) + " of " + std::to_string(sweep_reps));
        const SweepRun sequential = run_sweep_once(build_dir, domain(5), 1);
        const SweepRun parallel = run_sweep_once(build_dir, domain(5), kSweepJobs);
        // Lockstep: running side by side must not change a bit of any variant.
        if (sequential.metrics != parallel.metrics)
          throw std::runtime_error("the parallel sweep's metrics differ from the sequential sweep's");
        sequential_s.push_back(sequential.wall_s);
        parallel_s.push_back(parallel.wall_s);
        ratio.push_back(sequential.wall_s / parallel.wall_s);
      }
      const std::string what = "trep_launch with a sweep of pivs and pinv at radii 0.065 and 0.07 m (4 lockstep scenario runs, "
                               "logger on), wall time from start to exit";
      figures["sweep_speedup"]["sequential_s"] =
          scalar_figure(spread_of(sequential_s), "s", true, Target::none(), what + ", --jobs 1");
      figures["sweep_speedup"]["parallel_s"] = scalar_figure(spread_of(parallel_s), "s", true, Target::none(),
                                                             what + ", --jobs " + std::to_string(kSweepJobs));
      figures["sweep_speedup"]["ratio"] = scalar_figure(
          spread_of(ratio), "", true, Target::at_least(kSweepSpeedupTarget, "issue 12, part 4, on 2 cores"),
          "sequential_s / parallel_s of the same repetition (the variants' metrics bit-identical in both)");
    });
  }

  if (options.wants("live_view")) {
    measured(figures, {"live_view_step_us"}, Target::at_most(kLiveViewStepRatioTarget, "issue 9, part 5"), [&] {
      // Alternating, so that the machine's load drifts across every variant alike.
      struct Variant {
        const char* key;
        Viewer viewer;
        const char* what;
        std::vector<double> step_us;
        std::uint64_t viewer_states = 0, viewer_messages = 0, steps = 0;
      };
      std::vector<Variant> variants = {
          {"no_live_view", {}, "no live view", {}},
          {"live_view_no_client", {true, false}, "--live-view, no client connected", {}},
          {"one_client", {true, true}, "--live-view with Foxglove's Node client subscribed to every channel", {}}};
      int retried = 0;
      for (int r = 0; r < reps; ++r) {
        for (Variant& v : variants) {
          progress(std::string("lockstep scenario (pivs, logger on), ") + v.what + ", repetition " + std::to_string(r + 1) +
                   " of " + std::to_string(reps));
          LockstepRun run;
          // Once again after a failed run: under load the plant's RUNNING or STOPPING report can be
          // overwritten in its keep-last-1 asynchronous status writer before it goes out.
          for (int attempt = 0;; ++attempt) {
            try {
              run = run_lockstep_once(build_dir, domain(1), true, v.viewer);
              break;
            } catch (const std::exception& e) {
              throw_if_interrupted();
              if (attempt > 0) throw;
              progress(std::string("run failed, once again: ") + e.what());
              ++retried;
            }
          }
          v.step_us.push_back(run.step_us());
          v.viewer_states += run.viewer_states;
          v.viewer_messages += run.viewer_messages;
          v.steps += run.steps;
        }
      }
      const std::string what = "lockstep_step_us.logger_on's measure (the scenario's pivs run through trep_launch), ";
      json& node = figures["live_view_step_us"];
      for (const Variant& v : variants) {
        const std::string decoded = v.viewer.client ? "; the client decoded " + std::to_string(v.viewer_states) + " of " +
                                                          std::to_string(v.steps) + " states, " +
                                                          std::to_string(v.viewer_messages) + " messages in all"
                                                    : "";
        node[v.key] = scalar_figure(spread_of(v.step_us), "us", true, Target::none(), what + v.what + decoded);
      }
      auto ratio_to_none = [&](const Variant& v) {
        std::vector<double> ratio;
        for (std::size_t r = 0; r < v.step_us.size(); ++r) ratio.push_back(v.step_us[r] / variants[0].step_us[r]);
        return spread_of(ratio);
      };
      node["ratio"] = scalar_figure(ratio_to_none(variants[2]), "", true,
                                    Target::at_most(kLiveViewStepRatioTarget, "issue 9, part 5: within 10 % of none"),
                                    "one_client / no_live_view of the same repetition (" + std::to_string(retried) +
                                        " failed runs repeated)");
      node["ratio_no_client"] = scalar_figure(ratio_to_none(variants[1]), "", true, Target::none(),
                                              "live_view_no_client / no_live_view of the same repetition");
    });
  }

  if (options.wants("bridge")) {
    const std::string how = "heap allocations per period of the hardware bridge's loop (BridgeBackend read, write, "
                            "advance, as the plant driver calls them) against the paced trep_robot_emulator, " +
                            std::to_string(kBridgeLoopPeriods - kBridgeLoopStartPeriods) +
                            " periods after the first " + std::to_string(kBridgeLoopStartPeriods) +
                            ", before any DDS thread exists";
    figures["allocations_per_step"]["bridge"] =
        bridge_loop ? scalar_figure(spread_of({bridge_loop->allocations_per_step}), "allocations", std::nullopt,
                                    Target::at_most(0, "none per period, issue 12"), how)
                    : failed_figure(*bridge_loop_error, Target::at_most(0, "none per period, issue 12"));
    if (bridge_loop)
      figures["allocations_per_step"]["bridge_first_periods"] = scalar_figure(
          spread_of({static_cast<double>(bridge_loop->allocations_at_start)}), "allocations", std::nullopt,
          Target::none(), "heap allocations in all of the bridge loop's first " + std::to_string(kBridgeLoopStartPeriods) +
                              " periods together (it switches to running, and logs it, in those)");
    if (bridge_loop)
      figures["bridge_loop_step_us"] = stats_figure(p50_p99_mean({bridge_loop->step_us}, 1.0), "us", std::nullopt,
                                                    Target::none(), "p50",
                                                    "one period of the bridge's loop against the paced robot (its "
                                                    "physics and the UDP round trip included)");
    measured(figures, {"bridge_rt"}, Target::none(), [&] {
      progress("real time of the hardware bridge (trep_bridge_bench), " + number_text(options.rt_seconds) + " s per scheduling");
      const long seconds = static_cast<long>(std::max(options.rt_seconds, 3.0));
      json bridge = run_json_child("trep_bridge_bench",
                                   {(build_dir / "bench/trep_bridge_bench").string(), "--duration", std::to_string(seconds),
                                    "--domain", std::to_string(dds.domain_id + 4), "--bin-dir", build_dir.string()},
                                   std::chrono::seconds(seconds * 8 + 300), /*nonzero_ok=*/true);
      if (bridge.empty()) throw std::runtime_error("trep_bridge_bench measured nothing (both of its runs failed)");
      auto one = [](const json& v) { return Spread{1, v.get<double>(), v.get<double>(), v.get<double>()}; };
      auto triple = [&](const json& p) {
        return std::vector<std::pair<std::string, Spread>>{{"p50", one(p.at("p50"))}, {"p99", one(p.at("p99"))},
                                                           {"max", one(p.at("max"))}};
      };
      json converted = json::object();
      for (auto it = bridge.begin(); it != bridge.end(); ++it) {
        const json& r = it.value();
        const bool fifo = it.key() == "sched_fifo";
        const std::string how = std::string(fifo ? "SCHED_FIFO" : "normal scheduling") + ", " +
                                std::to_string(r.at("periods").get<long>()) + " periods (trep_bridge_bench, no logger)";
        json& node = converted[it.key()];
        node["jitter_us"] = stats_figure(
            triple(r.at("bridge_jitter_us")), "us", false,
            fifo ? Target::at_most(2 * r.at("cyclictest_us").at("p99").get<double>(), "2x cyclictest's p99 in the same run, issue 12")
                 : Target::none(),
            "p99", "the bridge's period jitter on the emulated robot's packets, " + how);
        node["sensor_to_command_us"] = stats_figure(triple(r.at("bridge_latency_us")), "us", false, Target::none(), "p99",
                                                    "sensor packet in to command packet out, " + how);
        node["late_fraction"] = scalar_figure(
            one(r.at("late_fraction")), "", false,
            fifo ? Target::at_most(0.005, "0.5 % with SCHED_FIFO, issue 12") : Target::none(),
            "periods the plant held the previous command, " + how + "; final: " + r.value("bridge_final_reason", ""));
        node["cyclictest_us"] = stats_figure(triple(r.at("cyclictest_us")), "us", std::nullopt, Target::none(), "p99",
                                             "cyclictest over the same run");
      }
      bridge = converted;
      figures["bridge_rt"] = bridge;
    });
  }

  machine["load_average_at_end"] = load_average();
  out["bench"]["duration_s"] = std::chrono::duration<double>(Clock::now() - started).count();
  out["machine"] = machine;
  for (auto it = figures.begin(); it != figures.end(); ++it) out[it.key()] = it.value();

  std::vector<std::pair<std::string, const json*>> all;
  collect_figures(figures, "", all);
  std::vector<std::string> missed;
  for (const auto& [path, f] : all)
    if (f->at("pass") == false) missed.push_back(path);
  out["bench"]["missed_targets"] = missed;

  print_figures(figures);
  std::printf("\nmachine: %s, %u cores, %s; load average %s at the start, %s at the end; %.0f s\n",
              machine["cpu_model"].get<std::string>().c_str(), machine["cores"].get<unsigned>(),
              machine["kernel"].get<std::string>().c_str(), machine["load_average_at_start"].dump().c_str(),
              machine["load_average_at_end"].dump().c_str(), out["bench"]["duration_s"].get<double>());
  std::printf("%zu target(s) missed%s\n", missed.size(), missed.empty() ? "" : (": " + json(missed).dump()).c_str());
  if (!options.json_file.empty()) {
    const fs::path path = fs::absolute(options.json_file);
    if (path.has_parent_path()) fs::create_directories(path.parent_path());
    std::ofstream file(path);
    file << out.dump(2) << "\n";
    if (!file) throw std::runtime_error("cannot write " + path.string());
    std::printf("figures written to %s\n", path.string().c_str());
  }
  std::vector<std::string> leftovers;
  for (int i = 0; i < kDomainsUsed; ++i) {
    const std::vector<std::string> files = trep::shm_port_files(dds.domain_id + i);
    leftovers.insert(leftovers.end(), files.begin(), files.end());
  }
  if (!leftovers.empty())
    std::printf("warning: %zu Fast DDS port file(s) of the bench's domains left in /dev/shm (e.g. %s)\n", leftovers.size(),
                leftovers.front().c_str());
  std::fflush(stdout);
  return options.strict && !missed.empty() ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{
      "TREP-R benchmark (issue 12): the lockstep budget (listener-to-listener DDS ping-pong, plant step, law) "
      "against the lockstep scenario, the recorder and its MCAP writer, and 1 kHz real time beside cyclictest, "
      "quiet and with one core under stress-ng, and a sweep's throughput with --jobs 2. Prints every figure with its "
      "target; --json writes them. "
      "Exit 0 once the figures are written, whatever they are (--strict: 1 if a target was missed); 2 on an error."};
  trep::CommonOptions common;
  common.domain_id = 150;
  trep::add_common_options(app, common);
  app.get_option("--domain")->description("first of the 7 private DDS domains the bench uses (default 150: 150-156)");
  // Every run of the bench has a graph id of its own; the roles get theirs from it.
  app.get_option("--graph")->group("");
  app.get_option("--model")->description(
      "TREP-R model YAML of the plant and law parts (default: model/trep_r.yaml; the scenario uses "
      "deploy/scenario.yaml's)");
  BenchOptions options;
  app.add_option("--json", options.json_file, "write every figure to this file, e.g. out/bench/bench.json");
  app.add_flag("--quick", options.quick,
               "for development: 2 repetitions, 10 s of real time, fewer round trips and law calls (not for the README)");
  app.add_flag("--strict", options.strict, "exit 1 if a figure missed its target (default: exit 0 once written)");
  std::optional<int> repetitions;
  std::optional<double> rt_seconds;
  app.add_option("--repetitions", repetitions, "repetitions of every timing figure (default 5, --quick 2)")
      ->check(CLI::Range(1, 100));
  app.add_option("--rt-seconds", rt_seconds, "seconds of each real-time run (default 60, --quick 10)")
      ->check(CLI::Range(3.0, 3600.0));
  app.add_option("--round-trips", options.round_trips, "timed ping-pong round trips per run (default 5000, --quick 2000)")
      ->check(CLI::PositiveNumber);
  app.add_option("--law-calls", options.law_calls, "timed calls of each law (default 1000000, --quick 200000)")
      ->check(CLI::PositiveNumber);
  app.add_option("--rt-laws", options.rt_laws,
                 "laws of the quiet real-time runs, each --rt-seconds long (default: all six; pivs must be first)")
      ->check(CLI::IsMember({"pivs", "pinv", "pivs_velocity", "pinv_velocity", "scvs", "pivs_sr"}))
      ->delimiter(',');
  app.add_option("--rt-priority", options.rt_priority,
                 "SCHED_FIFO priority of the real-time plant (controller one below; default 80; 0: normal scheduling)")
      ->check(CLI::Range(0, 98));
  app.add_option("--only", options.only,
                 "run only these parts: plant, law, pingpong, lockstep, composed, security, mcap, recorder, realtime, bridge, sweep, live_view "
                 "(comma-separated)")
      ->check(CLI::IsMember({"plant", "law", "pingpong", "lockstep", "composed", "security", "mcap", "recorder", "realtime", "bridge", "sweep", "live_view"}))
      ->delimiter(',');
  std::string role, reliability = "reliable";
  int command_readers = 1;
  app.add_option("--role", role, "internal: run as a ping-pong peer (controller or logger)")
      ->check(CLI::IsMember({"controller", "logger"}))
      ->group("");
  app.add_option("--reliability", reliability, "internal: the peer's readers (reliable or best_effort)")->group("");
  app.add_option("--command-readers", command_readers, "internal: command readers the controller role waits for")
      ->group("");
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_bench")) return *code;
  if (!role.empty()) {
    return trep::run_main("trep_bench_" + role, common, [&] {
      const Delivery delivery = parse_delivery(reliability);
      return role == "controller" ? run_controller_role(common.dds(), delivery, command_readers)
                                  : run_logger_role(common.dds(), delivery);
    });
  }
  for (int i = 0; i < argc; ++i) options.command_line += (i ? " " : "") + std::string(argv[i]);
  if (options.quick) {
    options.repetitions = 2;
    options.rt_seconds = 10;
    if (!app.count("--round-trips")) options.round_trips = 2000;
    if (!app.count("--law-calls")) options.law_calls = 200000;
  }
  if (repetitions) options.repetitions = *repetitions;
  if (rt_seconds) options.rt_seconds = *rt_seconds;
  if (options.rt_laws.empty() || options.rt_laws.front() != "pivs") {
    std::fprintf(stderr, "trep_bench: error: --rt-laws: pivs must come first (the headline figures and pivs_sr's friction come from it)\n");
    return 2;
  }
  return trep::run_main("trep_bench", common, [&] { return run_bench(options, common); });
}
