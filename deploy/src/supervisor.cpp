#include "trep/deploy/supervisor.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <trepPubSubTypes.h>

#include <csignal>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <stdexcept>
#include <thread>

#include "trep/components/realtime.hpp"
#include "trep/components/convert.hpp"
#include "trep/components/dds.hpp"
#include "trep/components/lifecycle.hpp"
#include "trep/components/paths.hpp"
#include "trep/components/process.hpp"
#include "trep/components/shm_files.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/hw_bridge/device_config.hpp"
#include "trep/model/model.hpp"
#include "trep/plant/plant_node.hpp"
#include "trep/trajectory/plan_message.hpp"

namespace trep::deploy {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

// The launcher's own view of the run. It reads only the diagnostics (they carry the state's base
// deflection and the command's torque), so the graph pays one extra delivery per period, not three,
// and the plan, whose length is the run's (trep::convert::plan_periods, as the plant's).
class Monitor {
 public:
  Monitor(const std::string& name, const dds::DdsOptions& options, double period_s)
      : period_s_(period_s),
        participant_(name, options),
        lifecycle_(participant_),
        diagnostics_(participant_, topics::kDiagnostics.name, topics::kDiagnostics.reader_profile,
                     [this](const ControllerDiagnostics& m, const auto&) { store(m); }),
        plans_(participant_, topics::kTrajectory.name, topics::kTrajectory.reader_profile,
               [this](const TrajectoryPlan& p, const auto&) { store(p); }) {}

  bool graph_matched() const { return diagnostics_.matched() >= 1 && plans_.matched() >= 1; }
  const lifecycle::GraphStatus& lifecycle() const { return lifecycle_; }
  const dds::Participant& participant() const { return participant_; }

  // Every period of the plan has its diagnostics.
  bool complete() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return plan_ && in_plan_ >= periods_;
  }

  // No diagnostics arrived for `quiet` (the graph has said everything).
  bool quiet_for(std::chrono::milliseconds quiet) const {
    std::lock_guard<std::mutex> lock(mutex_);
    return Clock::now() - last_arrival_ > quiet;
  }

  // The samples of the plan's periods (plan time >= 0), in seq order. `exact`: one per period of
  // the plan; else (a real-time robot, whose bridge answers only the newest packet when it falls
  // behind) at most that many, without gaps in seq.
  std::vector<ControllerDiagnostics> samples(bool exact) const {
    std::lock_guard<std::mutex> lock(mutex_);
    if (duplicates_ > 0) throw std::runtime_error(fmt::format("{} diagnostics arrived more than once", duplicates_));
    if (!plan_) throw std::runtime_error("no trajectory plan was received");
    std::vector<ControllerDiagnostics> out;
    out.reserve(periods_);
    std::optional<std::uint64_t> previous;
    for (const auto& [seq, d] : by_seq_) {
      if (d.plan_time_s() < 0) continue;
      if (previous && seq != *previous + 1)
        throw std::runtime_error(fmt::format("the diagnostics of periods {}..{} are missing", *previous + 1, seq - 1));
      previous = seq;
      out.push_back(d);
    }
    if (exact ? out.size() != periods_ : (out.empty() || out.size() > periods_))
      throw std::runtime_error(fmt::format("{} diagnostics in the plan's {} periods", out.size(), periods_));
    return out;
  }

  double motion_end_s() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return plan_ ? plan_->motion_end_s() : 0.0;
  }

  std::string progress() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return plan_ ? fmt::format("{} of {} diagnostics", in_plan_, periods_) : std::string("the trajectory plan");
  }

 private:
  void store(const ControllerDiagnostics& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    last_arrival_ = Clock::now();
    if (!by_seq_.emplace(m.seq(), m).second) {
      ++duplicates_;
    } else if (m.plan_time_s() >= 0) {
      ++in_plan_;
    }
  }
  void store(const TrajectoryPlan& p) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (plan_) return;  // the first plan is the run's
    plan_ = trajectory::from_message(p);
    periods_ = convert::plan_periods(p, period_s_);
  }

  const double period_s_;
  mutable std::mutex mutex_;
  std::map<std::uint64_t, ControllerDiagnostics> by_seq_;
  std::size_t duplicates_ = 0, in_plan_ = 0;
  std::optional<trajectory::Plan> plan_;
  std::uint64_t periods_ = 0;
  Clock::time_point last_arrival_ = Clock::now();
  dds::Participant participant_;
  lifecycle::GraphStatus lifecycle_;
  dds::Reader<ControllerDiagnostics, ControllerDiagnosticsPubSubType> diagnostics_;
  dds::Reader<TrajectoryPlan, TrajectoryPlanPubSubType> plans_;
};

// One row of the graph's process table: what the supervisor starts, watches and stops.
struct ProcessRow {
  std::string name;                // in the launcher's messages
  std::string participant;         // its name on trep/lifecycle; "" for a process without DDS (the emulator)
  std::vector<std::string> argv;
  bool starts_the_run = false;     // started once every other process is READY (the plant and its robot)
  bool may_finish = false;         // its exit ends the run (exit 0, or 3 when safe stops are results)
  bool stop_last = false;          // stopped after all the others (the logger, so that it records the whole run)
  std::string placement;           // its key in the config's hosts: (kPlacementKeys)
  // A composed deployment's container: the participants of the components it runs, each on
  // trep/lifecycle as its process would be (readiness and failures are theirs).
  std::vector<std::string> components = {};
};

// A child inherits the affinity of the thread that starts it: the launcher's thread is pinned to
// the child's CPUs while it starts it, then gets its own mask back (none: nothing changes).
class PinnedForStart {
 public:
  PinnedForStart(const std::string& name, const std::vector<int>& cpus) {
    if (cpus.empty()) return;
    launcher_cpus_ = allowed_cpus();
    pin_to_cpus(cpus);
    spdlog::debug("{} runs on CPU {}", name, fmt::join(cpus, ", "));
  }
  ~PinnedForStart() {
    if (launcher_cpus_.empty()) return;
    try {
      restore_cpus(launcher_cpus_);
    } catch (const std::invalid_argument& e) {
      spdlog::warn("the launcher's own CPUs: {}", e.what());
    }
  }
  PinnedForStart(const PinnedForStart&) = delete;
  PinnedForStart& operator=(const PinnedForStart&) = delete;

 private:
  std::vector<int> launcher_cpus_;
};

class Graph {
 public:
  // `host`: where a row not started here runs ("" every row is local).
  // `cpus`: the CPUs a row's process is pinned to (empty: the launcher's).
  Graph(const Monitor& monitor, std::function<std::string(const ProcessRow&)> host,
        std::function<std::vector<int>(const ProcessRow&)> cpus)
      : lifecycle_(monitor.lifecycle()), participant_(monitor.participant()), host_(std::move(host)), cpus_(std::move(cpus)) {}

  // Starts the row here, or, if it runs on another host, watches it there through its lifecycle.
  // `log_dir`: the process's stdout and stderr go to <log_dir>/<name>.log ("" the launcher's own).
  void start(const ProcessRow& row, const ChildProcess::Env& env, const std::string& log_dir) {
    if (host_(row).empty()) {
      spdlog::debug("starting {}: {}", row.name, fmt::join(row.argv, " "));
      const std::string log = log_dir.empty() ? "" : (std::filesystem::path(log_dir) / (row.name + ".log")).string();
      const PinnedForStart pinned(row.name, cpus_(row));
      children_.push_back(std::make_unique<ChildProcess>(row.name, row.argv, env, log, log));
    } else {
      children_.push_back(nullptr);
    }
    rows_.push_back(row);
  }
  // Throws naming the first process that ended, with its last lifecycle status, unless it may
  // finish and ended with exit 0 (or 3, its safe stop, when `safe_stop_ok`); true if it did.
  bool check(bool safe_stop_ok = false) {
    if (Clock::now() - segments_noted_ > 500ms) note_segments();
    // The run's end first: the other host of a split graph stops its processes as soon as it sees
    // the plant finish, which must not read as their unexpected end here.
    const bool split = std::any_of(children_.begin(), children_.end(), [](const auto& c) { return !c; });
    for (const bool finishing_rows : {true, false}) {
      for (std::size_t i = 0; i < children_.size(); ++i) {
        if (rows_[i].may_finish != finishing_rows) continue;
        if (!children_[i]) {
          if (check_remote(rows_[i], safe_stop_ok)) return true;
          continue;
        }
        // Here too its final status comes before its exit: the other host may act on it first.
        if (split && finishing_rows) {
          if (const std::optional<ProcessStatus> final_status = reported_final(rows_[i])) {
            if (final_status->state() == LifecycleState::LIFECYCLE_FINISHED || safe_stop_ok) return true;
            throw std::runtime_error(fmt::format("process '{}' failed: {}", rows_[i].name, lifecycle::describe(*final_status)));
          }
        }
        ChildProcess& child = *children_[i];
        if (const auto status = child.poll()) {
          if (rows_[i].may_finish && (*status == 0 || (safe_stop_ok && *status == plant::kExitSafeStop))) return true;
          std::string last;
          if (const auto reported = rows_[i].participant.empty() ? std::nullopt : lifecycle_.of(rows_[i].participant))
            last = ": last reported " + lifecycle::describe(*reported);
          if (!rows_[i].components.empty()) last = ": " + describe_components(rows_[i]);
          throw std::runtime_error(
              fmt::format("process '{}' ended unexpectedly ({}){}", child.name(), ChildProcess::describe(*status), last));
        }
      }
    }
    return false;
  }
  // The processes started so far that report on trep/lifecycle and are not READY yet, described.
  std::vector<std::string> not_ready() const {
    std::vector<std::string> names;
    for (const ProcessRow& row : rows_) {
      if (!row.participant.empty()) names.push_back(row.participant);
      names.insert(names.end(), row.components.begin(), row.components.end());
    }
    return lifecycle_.not_ready(names);
  }
  // Stops every process: all at once, then those started `stop_last`, each wave within one grace
  // period; returns the names of those that did not exit cleanly (`safe_stopped` may have ended in
  // its safe stop; a SIGKILL after the grace is unclean).
  std::vector<std::string> stop_all(const std::string& safe_stopped = "", std::vector<std::string>* killed_names = nullptr) {
    std::vector<std::string> unclean;
    for (const bool last : {false, true}) {
      std::vector<std::size_t> wave;
      for (std::size_t i = 0; i < children_.size(); ++i)
        if (children_[i] && rows_[i].stop_last == last) wave.push_back(i);
      for (std::size_t i : wave) children_[i]->send_signal(SIGTERM);
      const auto deadline = Clock::now() + kStopGrace;
      for (std::size_t i : wave) {
        ChildProcess& child = *children_[i];
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
        std::optional<int> status = child.wait_for(std::max(left, std::chrono::milliseconds(0)));
        const bool killed = !status;
        if (killed) {
          status = child.stop(0ms);
          if (killed_names != nullptr) killed_names->push_back(child.name());
        }
        const bool safe_stop = child.name() == safe_stopped && *status == plant::kExitSafeStop;
        if (killed || (*status != 0 && *status != 128 + SIGTERM && !safe_stop))
          unclean.push_back(child.name() + " (" + (killed ? "SIGKILL after " + std::to_string(kStopGrace.count()) + " ms"
                                                          : ChildProcess::describe(*status)) + ")");
      }
    }
    children_.clear();
    rows_.clear();
    // What a killed process could not release: its segments (its ports: PortSweep).
    if (const std::size_t removed = remove_dead_segments(segments_))
      spdlog::info("removed {} shared-memory files left by processes that were killed", removed);
    segments_.clear();
    return unclean;
  }
  // Records which shared-memory segments the graph's processes own (Fast DDS names them by no pid).
  void note_segments() {
    std::set<pid_t> pids;
    for (auto& child : children_)
      if (child && child->running()) pids.insert(child->pid());
    const std::set<std::string> now = shm_segments_of(pids);
    segments_.insert(now.begin(), now.end());
    segments_noted_ = Clock::now();
  }
  // On a failed run: the processes still running are stopped, and those that needed a SIGKILL named.
  ~Graph() {
    std::vector<std::string> killed;
    stop_all("", &killed);
    if (!killed.empty())
      spdlog::warn("{} did not stop within {} ms of SIGTERM: killed", fmt::join(killed, ", "), kStopGrace.count());
  }

 private:
  static constexpr std::chrono::milliseconds kStopGrace{3000};
  std::set<std::string> segments_;
  Clock::time_point segments_noted_{};
  // A container's components: the failed ones with their reasons; else those without a final
  // status (a component that failed before it could report: the container's error line names it);
  // then each one's last status.
  std::string describe_components(const ProcessRow& row) const {
    std::vector<std::string> failed, silent, all;
    for (const std::string& name : row.components) {
      const std::optional<ProcessStatus> status = lifecycle_.of(name);
      const std::string text = status ? lifecycle::describe(*status) : name + " reported nothing";
      if (status && status->state() == LifecycleState::LIFECYCLE_FAILED) failed.push_back(text);
      if (!status || (status->state() != LifecycleState::LIFECYCLE_FINISHED && status->state() != LifecycleState::LIFECYCLE_FAILED))
        silent.push_back(name);
      all.push_back(text);
    }
    if (!failed.empty()) return fmt::format("component {}", fmt::join(failed, "; component "));
    return fmt::format("{}last reported {}",
                       silent.empty() ? std::string()
                                      : fmt::format("no final status from component {} (trep_composed's error line names "
                                                    "the cause); ",
                                                    fmt::join(silent, ", ")),
                       fmt::join(all, "; "));
  }
  // Its final status (finished or failed) on trep/lifecycle, if it reported one.
  std::optional<ProcessStatus> reported_final(const ProcessRow& row) const {
    if (row.participant.empty()) return std::nullopt;
    const std::optional<ProcessStatus> status = lifecycle_.of(row.participant);
    if (!status || (status->state() != LifecycleState::LIFECYCLE_FINISHED && status->state() != LifecycleState::LIFECYCLE_FAILED))
      return std::nullopt;
    return status;
  }
  // A row on another host: its lifecycle says whether it finished, failed, or was lost (its
  // participant left the domain, or its lease expired, without a final status).
  bool check_remote(const ProcessRow& row, bool safe_stop_ok) {
    if (row.participant.empty()) return false;  // no DDS (the emulator): its host's launcher watches it
    const std::optional<ProcessStatus> status = lifecycle_.of(row.participant);
    if (!status) return false;
    const std::string where = fmt::format("process '{}' on host '{}'", row.name, host_(row));
    if (status->state() == LifecycleState::LIFECYCLE_FINISHED) {
      if (row.may_finish) return true;
      throw std::runtime_error(fmt::format("{} ended unexpectedly: last reported {}", where, lifecycle::describe(*status)));
    }
    if (status->state() == LifecycleState::LIFECYCLE_FAILED) {
      if (row.may_finish && safe_stop_ok) return true;
      throw std::runtime_error(fmt::format("{} failed: {}", where, lifecycle::describe(*status)));
    }
    if (participant_.participants_in_graph(row.participant) == 0)
      throw std::runtime_error(fmt::format("{} lost: its participant left the domain; last reported {}", where,
                                           lifecycle::describe(*status)));
    return false;
  }

  const lifecycle::GraphStatus& lifecycle_;
  const dds::Participant& participant_;
  std::function<std::string(const ProcessRow&)> host_;
  std::function<std::vector<int>(const ProcessRow&)> cpus_;
  std::vector<std::unique_ptr<ChildProcess>> children_;  // null: the row runs on another host
  std::vector<ProcessRow> rows_;
};

// Waits for `done` (which supervises the graph); throws on timeout, saying `what()` it waited for, or on Ctrl-C.
template <class Done, class What>
void supervise(double timeout_s, What what, Done done) {
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  while (!done()) {
    if (Shutdown::wait_for(10ms)) throw RunInterrupted();
    if (Clock::now() > deadline) throw std::runtime_error(fmt::format("timed out after {} s waiting for {}", timeout_s, what()));
  }
}

}  // namespace

void prepare_security(const SecurityConfig& security, const std::string& root) {
  if (!security.enabled) return;
  ChildProcess script("make_security",
                      {root + "/deploy/security/make_security.sh", security.dir, "--protection", security.protection});
  // Making ten keys takes ~2 s; a lock held by a concurrent launch may add its own run.
  for (int waited_ms = 0; !script.poll(); waited_ms += 10) {
    if (Shutdown::wait_for(10ms)) throw RunInterrupted();
    if (waited_ms > 120000) throw std::runtime_error("deploy/security/make_security.sh did not finish within 120 s");
  }
  if (const int status = *script.poll(); status != 0)
    throw std::runtime_error(fmt::format("deploy/security/make_security.sh {} failed ({})", security.dir,
                                         ChildProcess::describe(status)));
}

std::unique_ptr<ChildProcess> start_split_discovery(const LaunchConfig& config) {
  if (!config.discovery_peers.empty()) {
    std::vector<std::string> addresses;
    for (const auto& [host, address] : config.discovery_peers) addresses.push_back(address);
    setenv(dds::kDiscoveryPeersVariable, fmt::format("{}", fmt::join(addresses, ";")).c_str(), 1);
    spdlog::info("discovery by unicast to the hosts {} (no server)", fmt::join(addresses, ", "));
    return nullptr;
  }
  const DiscoveryServerConfig& server = config.discovery_server;
  if (server.host.empty()) return nullptr;
  // Every participant of this launcher and its children becomes the server's client.
  setenv("ROS_DISCOVERY_SERVER", server.locator().c_str(), 1);
  if (server.host != config.host) return nullptr;
  spdlog::info("starting the discovery server on {}", server.locator());
  return std::make_unique<ChildProcess>("discovery_server",
                                        std::vector<std::string>{"/usr/bin/fast-discovery-server", "-i", "0", "-l",
                                                                 server.address, "-p", std::to_string(server.port), "-x",
                                                                 source_path("deploy/discovery_server.xml")});
}

std::vector<std::string> composed_argv(const std::string& container, const std::vector<ComposedComponent>& components) {
  std::vector<std::string> argv = {container};
  for (const ComposedComponent& c : components) {
    argv.push_back(c.subcommand);
    if (!c.process_argv.empty()) argv.insert(argv.end(), c.process_argv.begin() + 1, c.process_argv.end());
  }
  return argv;
}

GraphRun run_graph(const LaunchConfig& config, const model::TrepModel& model, const RunSpec& run,
                   const std::string& friction_file) {
  // Last out: the ports a killed process of the graph held open, once the launcher's own are closed.
  struct PortSweep {
    int domain_id;
    ~PortSweep() {
      if (const std::size_t removed = remove_dead_ports(domain_id))
        spdlog::info("removed {} shared-memory port files that no live process holds", removed);
    }
  } port_sweep{config.domain_id};
  // A split graph's launchers run each run in a graph of its own, named alike on every host, so
  // that no host mistakes the statuses of a previous run for this one's.
  const bool split = !config.hosts.empty();
  const std::string graph_id = split ? config.graph + "-" + run.name : config.graph;
  dds::validate_graph_id(graph_id, "graph of run '" + run.name + "'");
  dds::DdsOptions dds_options{config.domain_id, config.qos_file, graph_id};
  if (config.security.enabled) dds_options.security_dir = config.security.dir;
  dds_options.identity = "trep_launch";
  Monitor monitor(split ? "trep_launch@" + config.host : "trep_launch", dds_options, model.control_period_s);
  const ChildProcess::Env env = {{"TREP_DOMAIN", std::to_string(config.domain_id)}, {"TREP_GRAPH", graph_id}};
  std::vector<std::string> common = {"--model", config.model_file, "--qos", config.qos_file,
                                     "--domain", std::to_string(config.domain_id), "--graph", graph_id};
  // Each process joins with the identity of its participant name (make_security.sh's roles).
  if (config.security.enabled) common.insert(common.end(), {"--security", config.security.dir});
  auto command = [&](const std::string& exe, std::vector<std::string> extra) {
    std::vector<std::string> argv = {config.bin_dir + "/" + exe};
    argv.insert(argv.end(), common.begin(), common.end());
    argv.insert(argv.end(), extra.begin(), extra.end());
    return argv;
  };

  // The process table: one row per process, in start order.
  std::vector<ProcessRow> table;
  GraphRun result;
  const PlantProcess& plant = plant_process(config.plant);
  const std::string& clock = run_clock(config, run);
  if (config.logger) {
    result.log_file = (std::filesystem::path(config.output_dir) / (run.name + ".mcap")).string();
    // A simulated lockstep run is logged on the plant's clock, so a viewer replays it at its pace.
    std::vector<std::string> args = {"--out", result.log_file, "--clock",
                                     clock == "lockstep" && !plant.hardware ? "sim" : "wall"};
    if (!config.logger_config.empty()) args.insert(args.end(), {"--config", config.logger_config});
    // Started first and stopped last, so it records the whole run.
    table.push_back({"logger", "trep_logger", command("logger/trep_logger", args), false, false, true, "logger"});
  }
  if (config.live_view.enabled) {
    // Beside the logger (its host, its last wave of the stop), so a viewer sees the run to its end.
    table.push_back({"live_view", "trep_live_view",
                     command("tools/live_view/trep_live_view",
                             {"--address", config.live_view.address, "--port", std::to_string(config.live_view.port)}),
                     false, false, true, "logger"});
  }
  const std::size_t scene_row = table.size();
  const bool scene = config.logger && config.scene.enabled;
  if (scene) {
    // On the logger's host: it reads the states best-effort, and its updates go into the log. It
    // stops in the first wave, before the logger (which then has its last update): in the last
    // wave its exit would wait out a killed logger's acknowledgments after the first wave did.
    table.push_back({"scene", "trep_scene",
                     command("tools/scene/trep_scene", {"--every", std::to_string(config.scene.every), "--start-timeout",
                                                        fmt::format("{}", config.start_timeout_s)}),
                     false, false, false, "logger"});
  }
  std::vector<std::string> trajectory_args;
  if (config.radius_m) trajectory_args = {"--radius", fmt::format("{:.17g}", *config.radius_m)};
  if (!config.plan_file.empty()) trajectory_args = {"--plan", config.plan_file};
  table.push_back({"trajectory", "trep_trajectory", command("trajectory/trep_trajectory", trajectory_args), false, false,
                   false, "trajectory"});
  std::vector<std::string> controller_args = {"--law", run.law, "--start-timeout", fmt::format("{}", config.start_timeout_s)};
  if (!friction_file.empty()) controller_args.insert(controller_args.end(), {"--friction", friction_file});
  // The other half of a real-time loop: scheduled like the plant (one step below it).
  if (clock == "realtime" && config.rt_priority > 0)
    controller_args.insert(controller_args.end(), {"--rt-priority", std::to_string(config.rt_priority - 1)});
  // The loop's transport: lockstep only (in real time a resent state would be a late one).
  const bool lockstep = clock == "lockstep";
  const std::string loop_transport = lockstep ? config.lockstep.transport : "reliable";
  controller_args.insert(controller_args.end(), {"--loop-transport", loop_transport});
  const std::size_t controller_row = table.size();
  table.push_back({"controller", dds::kControllerParticipant, command("controller/trep_controller", controller_args), false,
                   false, false, "controller"});

  std::vector<std::string> plant_args = {"--clock", clock, "--start-timeout", fmt::format("{}", config.start_timeout_s),
                                         "--rt-priority", std::to_string(config.rt_priority), "--loop-transport",
                                         loop_transport};
  if (lockstep && config.lockstep.resend_after_s)
    plant_args.insert(plant_args.end(), {"--resend-after", fmt::format("{:.17g}", *config.lockstep.resend_after_s)});
  if (lockstep && config.lockstep.lose_every > 0)
    plant_args.insert(plant_args.end(), {"--lose-every", std::to_string(config.lockstep.lose_every)});
  if (plant.hardware) {
    const HwConfig& hw = config.hw;
    std::string robot = hw.robot, bind = hw.bind;
    if (hw.emulator) {
      // Ports from the domain: graphs on different domains (parallel tests) never share them.
      const hw_bridge::Endpoint robot_endpoint = hw_bridge::emulated_robot_endpoint(config.domain_id);
      robot = robot_endpoint.to_string();
      bind = hw_bridge::emulated_bridge_endpoint(config.domain_id).to_string();
      std::vector<std::string> emulator = {config.bin_dir + "/hw_bridge/trep_robot_emulator", "--model", config.model_file,
                                           "--device", hw.device_file, "--config", hw.emulator_config,
                                           "--bridge", bind, "--port", std::to_string(robot_endpoint.port), "--log",
                                           (std::filesystem::path(config.output_dir) / (run.name + "_emulator.csv")).string()};
      if (clock == "lockstep") emulator.insert(emulator.end(), {"--paced", "--paced-timeout", fmt::format("{}", hw.paced_timeout_s)});
      emulator.insert(emulator.end(), {"--rt-priority", std::to_string(config.rt_priority > 0 ? config.rt_priority + 1 : 0)});
      if (!hw.emulator_initial_q_deg.empty())
        emulator.insert(emulator.end(), {"--initial-q-deg", fmt::format("{:.17g},{:.17g},{:.17g}", hw.emulator_initial_q_deg[0],
                                                                        hw.emulator_initial_q_deg[1], hw.emulator_initial_q_deg[2])});
      table.push_back({"robot_emulator", "", emulator, true, false, false, "plant"});
    }
    plant_args.insert(plant_args.end(), {"--device", hw.device_file, "--connect-timeout", fmt::format("{}", config.start_timeout_s)});
    if (!robot.empty()) plant_args.insert(plant_args.end(), {"--robot", robot});
    if (!bind.empty()) plant_args.insert(plant_args.end(), {"--bind", bind});
  }
  const std::size_t plant_row = table.size();
  // Its participant is named as its executable (trep_plant_sim, trep_hw_bridge).
  table.push_back({plant.name, std::filesystem::path(plant.executable).filename().string(),
                   command(plant.executable, plant_args), true, true, false, "plant"});

  // Whose readers the controller and the plant wait for comes from the table (the supervisor's own
  // reader included) and the topic catalog: the names, and their count as the floor.
  std::vector<std::string> participants;
  if (split) {
    for (const auto& [host, keys] : config.hosts) participants.push_back("trep_launch@" + host);
  } else {
    participants.push_back("trep_launch");
  }
  for (const ProcessRow& row : table)
    if (!row.participant.empty()) participants.push_back(row.participant);
  const std::string peers = fmt::format("{}", fmt::join(participants, ","));
  auto readers_of = [&](const topics::Topic& topic) {
    return std::to_string(std::count_if(participants.begin(), participants.end(),
                                        [&](const std::string& p) { return topics::read_by(topic, p); }));
  };
  table[controller_row].argv.insert(table[controller_row].argv.end(),
                                    {"--peers", peers, "--command-readers", readers_of(topics::kCommand), "--diagnostics-readers",
                                     readers_of(topics::kDiagnostics), "--estimate-readers", readers_of(topics::kBaseEstimate)});
  table[plant_row].argv.insert(table[plant_row].argv.end(),
                               {"--peers", peers, "--expect-readers", readers_of(topics::kPlantState)});
  if (scene) table[scene_row].argv.insert(table[scene_row].argv.end(), {"--peers", peers});

  // A composed deployment: the graph's components in one container, each with its process's flags.
  if (config.deployment == kDeploymentComposed) {
    std::vector<ComposedComponent> parts;
    ProcessRow container{"composed", "", {}, false, true, config.logger, "plant"};
    std::vector<ProcessRow> rest;
    for (ProcessRow& row : table) {
      const bool merged = row.name == "logger" || row.name == "trajectory" || row.name == "controller" || row.name == plant.name;
      if (!merged) {
        rest.push_back(std::move(row));
        continue;
      }
      parts.push_back({row.name, std::move(row.argv)});
      container.components.push_back(row.participant);
    }
    container.argv = composed_argv(config.bin_dir + "/" + kContainerExecutable, parts);
    spdlog::info("composed deployment: {} as components of one process ({})", fmt::join(container.components, ", "),
                 kContainerExecutable);
    rest.push_back(std::move(container));
    table = std::move(rest);
  }

  // The supervisor only starts, watches and stops: the graph first, then, once every process of it
  // reports READY on trep/lifecycle (and the launcher's own readers matched), the run's plant.
  // The host a row runs on when it is not this one ("" here).
  const auto elsewhere = [&](const ProcessRow& row) -> std::string {
    for (const auto& [host, keys] : config.hosts)
      if (std::find(keys.begin(), keys.end(), row.placement) != keys.end()) return host == config.host ? "" : host;
    return "";
  };
  Graph graph(monitor, elsewhere, [&](const ProcessRow& row) {
    const auto it = config.cpus_of_placement.find(row.placement);
    return it == config.cpus_of_placement.end() ? std::vector<int>{} : it->second;
  });
  if (config.logger && !elsewhere(table.front()).empty()) result.log_file.clear();  // the log is on the logger's host
  for (const ProcessRow& row : table)
    if (!row.starts_the_run) graph.start(row, env, config.process_log_dir);
  supervise(
      config.start_timeout_s,
      [&] {
        const std::vector<std::string> waiting = graph.not_ready();
        return (waiting.empty() ? std::string("the launcher's readers to match")
                                : fmt::format("the graph to be ready: {}", fmt::join(waiting, "; "))) +
               replaced_ports_note();
      },
      [&] {
        // A container holding the plant may finish its run before this sees it ready.
        return graph.check(run.allow_safe_stop) || (monitor.graph_matched() && graph.not_ready().empty());
      });
  for (const ProcessRow& row : table)
    if (row.starts_the_run) graph.start(row, env, config.process_log_dir);
  const auto t0 = Clock::now();
  supervise(config.run_timeout_s, [] { return std::string("the run to complete"); },
            [&] { return graph.check(run.allow_safe_stop); });
  const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();

  // A real-time robot's bridge skips the packets it fell behind on: it publishes fewer states than
  // the plan has periods, and the run is complete once the graph has gone quiet.
  const bool exact = !(plant.hardware && clock == "realtime");
  supervise(10.0, [&] { return "the last samples (" + monitor.progress() + ")"; },
            [&] { return monitor.complete() || (!exact && monitor.quiet_for(500ms)); });
  const std::vector<std::string> unclean = graph.stop_all(run.allow_safe_stop ? plant.name : "");
  if (!unclean.empty()) throw std::runtime_error(fmt::format("processes did not stop cleanly: {}", fmt::join(unclean, ", ")));
  result.diagnostics = monitor.samples(exact);
  spdlog::info("{}: {} periods in {:.2f} s wall{}{}", run.name, result.diagnostics.size(), wall_s,
               exact ? "" : " (the bridge answers only the newest packet when behind)", dds::undecodable_note());
  result.motion_end_s = monitor.motion_end_s();
  return result;
}

}  // namespace trep::deploy
