#pragma once
// A plant process's DDS side, the same for every backend (plant_sim, hw_bridge):
// output trep/plant/state every control period; inputs trep/controller/command (the answer to a
// state, by seq) and trep/trajectory (the plan's end is the run's end, unless a duration is given).
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

#include "trep/components/dds.hpp"
#include "trep/components/topics.hpp"
#include "trep/plant/driver.hpp"

namespace trep::plant {

enum class Source { Simulated, Hardware };

struct PlantNodeOptions {
  Source source = Source::Simulated;
  DriverOptions driver;
  int expect_state_readers = 1;   // matched before the first state goes out
  // The graph's processes whose state readers (and the controller's command writer) must match
  // before the first state goes out (--peers; the supervisor passes its process table).
  std::vector<std::string> peers = {"trep_trajectory", "trep_controller"};
  std::string peers_flag = "trep_trajectory,trep_controller";  // --peers as given, parsed by finish_plant_node_flags
  // Lockstep: how the plant's command reader takes the answers (--loop-transport), and the
  // resend delay unless --resend-after gave one (driver.resend_after_s < 0 until then).
  topics::LoopTransport loop_transport = topics::LoopTransport::Reliable;
  std::string loop_transport_flag = "reliable";
  // Test only (--lose-every N, lockstep): the loop loses samples on purpose. In every N periods
  // the first copy of one state is never written and the first copy of another period's answer
  // is dropped on arrival, as a best-effort transport may; 0: off.
  std::uint64_t lose_every = 0;
  double start_timeout_s = 30;
  int rt_priority = 80;           // real time: SCHED_FIFO priority of every thread (0: normal scheduling)
  // Called once the run is over and the backend deactivated, before the DDS teardown (which is
  // bounded: see exit_guard.hpp): a plant's own last words (the bridge's final status).
  std::function<void()> on_finished;
};

// Configures the backend, waits for the graph (bounded, Ctrl-C honoured), activates the backend
// (a robot homes then), runs the driver, deactivates the backend whatever happened, and prints the
// run's summary. The caller owns the participant, so a plant can add topics of its own (the
// bridge's status and e-stop). Returns 0 for a completed or interrupted run, 3 for a run that
// ended in a fault or a safe stop (said on stderr); throws std::runtime_error for start-up failures.
int run_plant_node(Backend& backend, const model::ModelParams& params, const PlantNodeOptions& options,
                   dds::Participant& participant);

// The flags every plant process shares (--clock with `clock`'s value as default, --duration,
// --expect-readers, --peers, --start-timeout, --command-timeout, --deadline-fraction, --watchdog-periods,
// --loop-transport, --resend-after, --lose-every).
void add_plant_node_flags(CLI::App& app, PlantNodeOptions& options, std::string& clock);
// After parsing: the clock mode, the period, the loop transport and its resend delay into
// `options` (the numbers were range-checked by the flags' validators, command_line.hpp). Throws
// std::invalid_argument for a bad transport, or a lossy or resending loop outside lockstep.
void finish_plant_node_flags(PlantNodeOptions& options, const std::string& clock, double period_s);
// Real time with rt_priority > 0: SCHED_FIFO and locked memory (components/realtime.hpp), logged.
// Call after every input check and before the participant, so that every DDS thread inherits it.
void enter_realtime_scheduling(const PlantNodeOptions& options);

// Lockstep resend delays by transport: best-effort loses a sample only to an overflow or the
// network, so 10 ms (some 30 answers' time) is soon; reliable resends only when a writer dropped
// its reader's proxy (a discovery server gone, measured), so 1 s.
inline constexpr double kResendAfterBestEffortS = 0.01;
inline constexpr double kResendAfterReliableS = 1.0;

// Exit code of a run that ended in a fault or a safe stop.
inline constexpr int kExitSafeStop = 3;

}  // namespace trep::plant
