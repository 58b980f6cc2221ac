// trep_bench: the lockstep loop's time budget, part by part, next to the real graph.
//   1. Fast DDS ping-pong of a PlantState between two processes (this binary, re-run with --echo)
//   2. SimbodyPlant::step in the scenario's closed loop; step_velocity (joint rate servo) under
//      the velocity law
//   3. pivs_torque over the scenario's states, with a heap-allocation count
//   4. the lockstep scenario through trep_launch (wall time per control step)
#include <trepPubSubTypes.h>
#include <unistd.h>

#include <algorithm>
#include <numeric>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "trep/components/app.hpp"
#include "trep/components/dds.hpp"
#include "trep/components/process.hpp"
#include "trep/components/shm_files.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/components/temp_dir.hpp"
#include "trep/controller/laws.hpp"
#include "trep/controller/pivs.hpp"
#include "trep/model/model.hpp"
#include "trep/plant_sim/simbody_plant.hpp"
#include "trep/trajectory/trajectory.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using trep::controller::LawDiagnostics;
using trep::controller::TaskReference;
using trep::controller::TorqueCommand;

constexpr const char* kPingTopic = "trep/bench/ping";
constexpr const char* kPongTopic = "trep/bench/pong";

// Targets of the budget (plant step: the figure measured in shared/docs/stack.md).
constexpr double kRatioTarget = 1.3;
constexpr double kLawTargetNs = 5000;
constexpr double kPlantReferenceUs = 70;
// Issue: plant (and emulator) step one period with the velocity servo on in <= 30 % of the period.
constexpr double kVelocityStepShare = 0.3;

struct BenchOptions {
  int round_trips = 5000;
  int warmup = 500;
  long law_calls = 1000000;
  std::vector<std::string> only;
  bool echo = false;
  bool wants(const std::string& part) const {
    return only.empty() || std::find(only.begin(), only.end(), part) != only.end();
  }
};

struct Stats {
  std::size_t n = 0;
  double mean = 0, median = 0, p99 = 0, max = 0;
};

Stats summarize(std::vector<double> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  // Nearest-rank percentiles.
  auto rank = [&](double p) {
    return v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(p * v.size())) - 1)];
  };
  s.median = rank(0.5);
  s.p99 = rank(0.99);
  s.max = v.back();
  return s;
}

double micros(Clock::duration d) { return std::chrono::duration<double, std::micro>(d).count(); }

void progress(const char* what) {
  std::fprintf(stderr, "trep_bench: %s...\n", what);
}

void throw_if_interrupted() {
  if (trep::Shutdown::requested()) throw std::runtime_error("interrupted");
}

// ---------------------------------------------------------------------------------------------
// 1. DDS ping-pong

// The echo peer answers from inside its reader listener, like the controller does.
int run_echo(const trep::dds::DdsOptions& dds) {
  trep::dds::Participant participant("trep_bench_echo", dds);
  trep::dds::Writer<trep::PlantState, trep::PlantStatePubSubType> pong(participant, kPongTopic,
                                                                       trep::dds::kStreamWriterProfile);
  trep::dds::Reader<trep::PlantState, trep::PlantStatePubSubType> ping(
      participant, kPingTopic, trep::dds::kStreamReaderProfile,
      [&](const trep::PlantState& msg, const auto&) { pong.write(msg); });
  trep::Shutdown::wait();
  return 0;
}

// Latest pong, handed from the listener thread to the timing thread (the plant's mailbox pattern,
// so the round trip includes the same thread hop as the graph's).
class PongMailbox {
 public:
  void put(std::uint64_t seq) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      latest_ = std::max(latest_, seq);
    }
    arrived_.notify_one();
  }
  bool wait_for(std::uint64_t seq, Clock::duration timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    return arrived_.wait_for(lock, timeout, [&] { return latest_ >= seq; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::uint64_t latest_ = 0;
};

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

struct PingPongResult {
  Stats rtt_us;
  std::size_t sample_bytes = 0;
};

PingPongResult run_pingpong(const BenchOptions& options, const trep::dds::DdsOptions& dds, const std::string& self) {
  PongMailbox mailbox;
  trep::dds::Participant participant("trep_bench_ping", dds);
  trep::dds::Writer<trep::PlantState, trep::PlantStatePubSubType> ping(participant, kPingTopic,
                                                                       trep::dds::kStreamWriterProfile);
  trep::dds::Reader<trep::PlantState, trep::PlantStatePubSubType> pong(
      participant, kPongTopic, trep::dds::kStreamReaderProfile,
      [&](const trep::PlantState& msg, const auto&) { mailbox.put(msg.seq()); });

  trep::ChildProcess echo("echo", {self, "--echo", "--domain", std::to_string(dds.domain_id), "--qos", dds.qos_file,
                                   "--log-level", "warn"});
  if (!ping.wait_for_readers(1, 20s) || !pong.wait_for_writers(1, 20s))
    throw std::runtime_error("the echo peer did not match within 20 s (ping readers " +
                             std::to_string(ping.matched()) + ", pong writers " + std::to_string(pong.matched()) + ")");

  trep::PlantState msg = sample_state();
  PingPongResult result;
  result.sample_bytes = trep::PlantState::getCdrSerializedSize(msg) + 4;  // + encapsulation header

  // Matching is seen per side: resend the first ping until the echo's writer has matched us too.
  std::uint64_t seq = 1;
  msg.seq(seq);
  const auto prime_deadline = Clock::now() + 20s;
  for (;;) {
    ping.write(msg);
    if (mailbox.wait_for(seq, 100ms)) break;
    throw_if_interrupted();
    if (Clock::now() > prime_deadline || !echo.running())
      throw std::runtime_error("no answer from the echo peer within 20 s");
  }

  std::vector<double> rtt;
  rtt.reserve(options.round_trips);
  for (int i = 0; i < options.warmup + options.round_trips; ++i) {
    msg.seq(++seq);
    const auto t0 = Clock::now();
    if (!ping.write(msg)) throw std::runtime_error("cannot write ping " + std::to_string(seq));
    if (!mailbox.wait_for(seq, 5s)) throw std::runtime_error("pong " + std::to_string(seq) + " lost (5 s)");
    const auto t1 = Clock::now();
    if (i >= options.warmup) rtt.push_back(micros(t1 - t0));
    if ((i & 255) == 0) throw_if_interrupted();
  }
  const int status = echo.stop(3000ms);
  if (status != 0) throw std::runtime_error("echo peer did not exit cleanly: " + trep::ChildProcess::describe(status));
  result.rtt_us = summarize(std::move(rtt));
  return result;
}

// ---------------------------------------------------------------------------------------------
// 2 and 3. Closed loop: plant steps timed, law inputs recorded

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

LawResult run_law(const trep::model::TrepModel& model, const std::vector<LawInput>& inputs, long calls) {
  const trep::controller::PivsGains& gains = model.gains;
  TorqueCommand command;
  LawDiagnostics diag;
  return time_law(inputs, calls, [&](const LawInput& in) {
    trep::controller::pivs_torque(model.params, gains, in.state, in.base_ddx_m_s2, in.ref, command, diag);
    return command.tau[0];
  });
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

// ---------------------------------------------------------------------------------------------
// 4. The scenario through the launcher

using trep::TempDir;

struct ScenarioResult {
  std::uint64_t steps = 0;
  double plant_wall_s = 0;     // plant's own loop: excludes process start-up and matching
  double launcher_wall_s = 0;  // launcher's: from starting the plant to its exit
  double process_wall_s = 0;   // whole trep_launch process
  double step_us() const { return plant_wall_s * 1e6 / steps; }
};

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

ScenarioResult run_scenario(const fs::path& build_dir, int domain, bool with_logger) {
  const fs::path launcher = build_dir / "deploy" / "trep_launch";
  TempDir tmp("trep_bench");
  const fs::path err = fs::path(tmp.path()) / "launch.stderr";
  const auto t0 = Clock::now();
  trep::ChildProcess child("trep_launch",
                           {launcher.string(), "--law", "pivs", "--domain", std::to_string(domain), "--out",
                            (fs::path(tmp.path()) / "out").string(), "--no-plots", with_logger ? "--no-plots" : "--no-logger"},
                           {{"TREP_LOG_LEVEL", "info"}},  // the plant's summary is an info line
                           (fs::path(tmp.path()) / "launch.stdout").string(), err.string());
  std::optional<int> status;
  while (!(status = child.poll())) {
    if (trep::Shutdown::wait_for(20ms)) {
      child.stop(5000ms);
      throw std::runtime_error("interrupted");
    }
    if (Clock::now() - t0 > 900s) {
      child.stop(5000ms);
      throw std::runtime_error("trep_launch did not finish within 900 s");
    }
  }
  ScenarioResult result;
  result.process_wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const std::string log = read_text(err);
  if (*status != 0)
    throw std::runtime_error("trep_launch failed (" + trep::ChildProcess::describe(*status) + "):\n" +
                             tail_lines(log, 8));
  std::smatch m;
  if (!std::regex_search(log, m, std::regex(R"(completed (\d+) steps in ([0-9.]+) s wall)")))
    throw std::runtime_error("no 'completed N steps in X s wall' line from the plant in trep_launch's stderr");
  result.steps = std::stoull(m[1]);
  result.plant_wall_s = std::stod(m[2]);
  if (std::regex_search(log, m, std::regex(R"(pivs: \d+ periods in ([0-9.]+) s wall)")))
    result.launcher_wall_s = std::stod(m[1]);
  if (result.steps == 0 || result.plant_wall_s <= 0)
    throw std::runtime_error("implausible plant summary in trep_launch's stderr");
  return result;
}

// ---------------------------------------------------------------------------------------------
// Report

void print_row(const char* part, const Stats& s, int decimals, const char* unit, const char* note) {
  std::printf("  %-26s %9zu %10.*f %10.*f %10.*f %10.*f  %-3s %s\n", part, s.n, decimals, s.mean, decimals, s.median,
              decimals, s.p99, decimals, s.max, unit, note);
}

const char* verdict(bool ok) { return ok ? "ok" : "MISSED"; }

// Issue 4: every law within 2 us per step on this machine.
constexpr double kEveryLawTargetNs = 2000.0;

int run_bench(const BenchOptions& options, const trep::CommonOptions& common) {
  const trep::dds::DdsOptions dds = common.dds();
  if (options.wants("scenario") && dds.domain_id >= 232)
    throw std::runtime_error("--domain: the scenario uses domain + 1, so at most 231");
  const fs::path self = fs::canonical("/proc/self/exe");
  const fs::path build_dir = self.parent_path().parent_path();
  if (options.wants("scenario") && access((build_dir / "deploy" / "trep_launch").c_str(), X_OK) != 0)
    throw std::runtime_error("launcher not found: " + (build_dir / "deploy" / "trep_launch").string());
  const trep::model::TrepModel model = trep::model::load_model(common.model_path());

  // The law and the plant run first, before any DDS thread exists, so the allocation count sees
  // only the timed loop.
  std::optional<ClosedLoop> loop;
  std::optional<VelocityLoop> velocity_loop;
  std::optional<LawResult> law;
  std::vector<std::pair<std::string, LawResult>> every_law;
  std::optional<PingPongResult> pingpong;
  std::optional<ScenarioResult> scenario, scenario_logged;
  if (options.wants("plant") || options.wants("law")) {
    progress("closed loop (Simbody plant + pivs law, the scenario's 4 s)");
    loop = run_closed_loop(model);
  }
  if (options.wants("plant")) {
    progress("velocity-mode closed loop (Simbody plant with its joint rate servo + pivs_velocity law)");
    velocity_loop = run_velocity_loop(model);
  }
  if (options.wants("law")) {
    progress("control law alone");
    law = run_law(model, loop->inputs, options.law_calls);
    every_law = run_every_law(model, loop->inputs, options.law_calls);
  }
  if (options.wants("pingpong")) {
    progress("DDS ping-pong with an echo process");
    pingpong = run_pingpong(options, dds, self.string());
  }
  if (options.wants("scenario")) {
    progress("lockstep scenario through trep_launch");
    // The graph of trajectory, controller and plant; then the same with the logger recording it.
    scenario = run_scenario(build_dir, dds.domain_id + 1, false);
    scenario_logged = run_scenario(build_dir, dds.domain_id + 1, true);
  }

  std::string domains = std::to_string(dds.domain_id);
  if (options.wants("scenario")) domains += " / " + std::to_string(dds.domain_id + 1);
  std::printf("\nTREP-R latency budget (%u CPUs, domain %s)\n\n", std::thread::hardware_concurrency(),
              domains.c_str());
  std::printf("  %-26s %9s %10s %10s %10s %10s\n", "part", "samples", "mean", "median", "p99", "max");
  char note[200];
  if (pingpong) {
    std::snprintf(note, sizeof note, "PlantState %zu B, stream_writer/reader, echo from its listener",
                  pingpong->sample_bytes);
    print_row("1 DDS ping-pong RTT", pingpong->rtt_us, 1, "us", note);
  }
  if (loop && options.wants("plant")) {
    std::snprintf(note, sizeof note,
                  "SimbodyPlant::step, accuracy %.0e, %.0f ms, pivs closed loop (max|x_b| %.3f mm)", loop->accuracy,
                  loop->period_s * 1e3, loop->max_abs_base_x_m * 1e3);
    print_row("2 plant step", loop->step_us, 1, "us", note);
  }
  if (velocity_loop) {
    std::snprintf(note, sizeof note, "SimbodyPlant::step_velocity (joint rate servo), pivs_velocity closed loop "
                  "(max|x_b| %.3f mm, max tip error %.3f mm, %zu torque-limited periods)",
                  velocity_loop->max_abs_base_x_m * 1e3, velocity_loop->max_tip_error_m * 1e3,
                  velocity_loop->limited_periods);
    print_row("2b plant step_velocity", velocity_loop->step_us, 1, "us", note);
  }
  auto print_work = [](const char* part, const PlantWork& w) {
    std::printf("  %-26s %9s %10.1f realizations/period (max %lld), %.2f integrator steps/period, %lld rejected, "
                "%llu heap allocations\n",
                part, "", w.realizations_per_period, static_cast<long long>(w.max_realizations), w.steps_per_period,
                static_cast<long long>(w.rejected_steps), static_cast<unsigned long long>(w.allocations));
  };
  if (loop && options.wants("plant")) print_work("  step work", loop->work);
  if (velocity_loop) print_work("  step_velocity work", velocity_loop->work);
  if (law) {
    std::snprintf(note, sizeof note, "pivs_torque over %zu scenario states; clock reads ~%.0f ns included",
                  law->distinct_states, law->timer_overhead_ns);
    print_row("3 control law", law->ns, 0, "ns", note);
    std::printf("  %-26s %9s %10llu\n", "  heap allocations", "", static_cast<unsigned long long>(law->allocations));
  }
  if (scenario) {
    std::printf("  %-26s %9llu %10.1f %10s %10s %10s  %-3s %s\n", "4 scenario step (lockstep)",
                static_cast<unsigned long long>(scenario->steps), scenario->step_us(), "-", "-", "-", "us",
                "mean: plant's loop wall / steps (excludes start-up)");
    std::printf("  %-26s %9s %10.3f s plant loop, %.3f s launcher run, %.3f s whole trep_launch\n",
                "  wall", "", scenario->plant_wall_s, scenario->launcher_wall_s, scenario->process_wall_s);
    std::printf("  %-26s %9llu %10.1f %10s %10s %10s  %-3s %s\n", "4b same, logger recording",
                static_cast<unsigned long long>(scenario_logged->steps), scenario_logged->step_us(), "-", "-", "-", "us",
                "mean; the logger reads state, command and diagnostics");
  }
  std::printf("\n");

  if (scenario) {
    const double simulated_s = scenario->steps * model.control_period_s;
    std::printf("  scenario real-time factor      %8.2f  (%.3f s simulated / %.3f s wall)\n",
                simulated_s / scenario->plant_wall_s, simulated_s, scenario->plant_wall_s);
  }
  std::optional<double> ratio;
  if (scenario && pingpong && loop && law && options.wants("plant")) {
    // The scenario yields only a mean (loop wall / steps), so the ratio compares means; the
    // median-based figure is printed beside it.
    const double budget_us = pingpong->rtt_us.mean + loop->step_us.mean + law->ns.mean * 1e-3;
    const double budget_median_us = pingpong->rtt_us.median + loop->step_us.median + law->ns.median * 1e-3;
    ratio = scenario->step_us() / budget_us;
    std::printf("  budget RTT + plant + law       %8.2f us (means: %.2f + %.2f + %.3f)\n", budget_us,
                pingpong->rtt_us.mean, loop->step_us.mean, law->ns.mean * 1e-3);
    std::printf("  scenario step / budget         %8.3f  (against the medians' sum %.2f us: %.3f)\n", *ratio,
                budget_median_us, scenario->step_us() / budget_median_us);
  }

  auto target = [](const std::string& label, const std::string& value, const std::string& status) {
    std::printf("    %-34s %12s   %s\n", label.c_str(), value.c_str(), status.c_str());
  };
  auto fixed = [](double v, int decimals, const char* unit) {
    char text[64];
    std::snprintf(text, sizeof text, "%.*f%s", decimals, v, unit);
    return std::string(text);
  };
  std::printf("\n  targets\n");
  const std::string ratio_label = "scenario step / budget <= " + fixed(kRatioTarget, 1, "");
  if (ratio) {
    target(ratio_label, fixed(*ratio, 3, ""), verdict(*ratio <= kRatioTarget));
  } else {
    target(ratio_label, "n/a", "(needs all four parts)");
  }
  if (law) {
    target("law median <= " + fixed(kLawTargetNs * 1e-3, 0, " us"), fixed(law->ns.median * 1e-3, 3, " us"),
           verdict(law->ns.median <= kLawTargetNs));
    target("law heap allocations == 0", std::to_string(law->allocations), verdict(law->allocations == 0));
  }
  if (loop && options.wants("plant"))
    target("plant step ~" + fixed(kPlantReferenceUs, 0, " us") + " (reference)", fixed(loop->step_us.median, 2, " us"),
           fixed(100.0 * (loop->step_us.median / kPlantReferenceUs - 1.0), 0, "% vs reference"));
  if (velocity_loop) {
    const double budget_us = kVelocityStepShare * model.control_period_s * 1e6;
    target("step_velocity p99 <= " + fixed(budget_us, 0, " us") + " (30 % of the period)",
           fixed(velocity_loop->step_us.p99, 1, " us"), verdict(velocity_loop->step_us.p99 <= budget_us));
  }

  if (!every_law.empty()) {
    std::printf("\n  every law through compute_command (%ld calls each over the scenario's states)\n", options.law_calls);
    std::printf("  %-16s %10s %10s %10s %12s   %s\n", "law", "mean ns", "median ns", "p99 ns", "allocations",
                "target median <= 2 us, 0 allocations");
    for (const auto& [name, r] : every_law)
      std::printf("  %-16s %10.0f %10.0f %10.0f %12llu   %s\n", name.c_str(), r.ns.mean, r.ns.median, r.ns.p99,
                  static_cast<unsigned long long>(r.allocations),
                  verdict(r.ns.median <= kEveryLawTargetNs && r.allocations == 0));
  }

  std::vector<std::string> leftovers = trep::shm_port_files(dds.domain_id);
  if (options.wants("scenario")) {
    const std::vector<std::string> more = trep::shm_port_files(dds.domain_id + 1);
    leftovers.insert(leftovers.end(), more.begin(), more.end());
  }
  // Our own participant is gone only after run_pingpong returned, so this sees the final state.
  if (!leftovers.empty())
    std::printf("\n  warning: %zu Fast DDS port file(s) of the bench's domains left in /dev/shm (e.g. %s)\n",
                leftovers.size(), leftovers.front().c_str());
  std::fflush(stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{
      "TREP-R benchmark: DDS round trip, plant step and control law timed alone, next to the lockstep "
      "scenario's time per control step (prints figures and targets)"};
  trep::CommonOptions common;
  common.domain_id = 150;
  trep::add_common_options(app, common);
  app.get_option("--domain")->description(
      "private DDS domain of the ping-pong; the scenario uses domain + 1 (default 150)");
  app.get_option("--qos")->description(
      "Fast DDS QoS XML profiles of the ping-pong (default: $TREP_QOS_FILE or deploy/qos.xml)");
  app.get_option("--model")->description(
      "TREP-R model YAML of the plant and law parts (default: model/trep_r.yaml; the scenario uses "
      "deploy/scenario.yaml's)");
  BenchOptions options;
  app.add_option("--round-trips", options.round_trips, "timed ping-pong round trips (default 5000)")
      ->check(CLI::PositiveNumber);
  app.add_option("--warmup", options.warmup, "untimed round trips first (default 500)")->check(CLI::NonNegativeNumber);
  app.add_option("--law-calls", options.law_calls, "timed control-law calls (default 1000000)")
      ->check(CLI::PositiveNumber);
  app.add_option("--only", options.only, "run only these parts: pingpong, plant, law, scenario (comma-separated)")
      ->check(CLI::IsMember({"pingpong", "plant", "law", "scenario"}))
      ->delimiter(',');
  app.add_flag("--echo", options.echo, "internal: run as the ping-pong echo peer")->group("");
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_bench")) return *code;
  if (options.echo) return trep::run_main("trep_bench_echo", common, [&] { return run_echo(common.dds()); });
  return trep::run_main("trep_bench", common, [&] { return run_bench(options, common); });
}
