// trep_hw_bridge: the robot behind the plant seam (components/plant) over the device protocol
// (hw_bridge/PROTOCOL.md). Same topics as trep_plant_sim, plus trep/bridge/status and trep/bridge/estop.
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <trepPubSubTypes.h>

#include <atomic>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "trep/components/app.hpp"
#include "trep/components/paths.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/hw_bridge/bridge_backend.hpp"
#include "trep/plant/plant_node.hpp"

namespace {

using trep::hw_bridge::BridgeState;
using trep::hw_bridge::BridgeStatusSnapshot;

trep::BridgeState to_message(BridgeState s) {
  switch (s) {
    case BridgeState::Idle: return trep::BRIDGE_IDLE;
    case BridgeState::Ready: return trep::BRIDGE_READY;
    case BridgeState::Running: return trep::BRIDGE_RUNNING;
    case BridgeState::Fault: return trep::BRIDGE_FAULT;
    case BridgeState::Estop: return trep::BRIDGE_ESTOP;
  }
  return trep::BRIDGE_FAULT;
}

void fill(const BridgeStatusSnapshot& s, std::uint64_t seq, trep::BridgeStatus& m) {
  m.seq(seq);
  m.stamp_s(s.stamp_s);
  m.state(to_message(s.state));
  m.reason(s.reason);
  m.device_paced(s.device_paced);
  m.estop_latched(s.estop_latched);
  m.safe_stop(s.safe_stop);
  m.periods(s.periods);
  m.period_mean_us(s.period_mean_us);
  m.jitter_p50_us(s.jitter_p50_us);
  m.jitter_p99_us(s.jitter_p99_us);
  m.jitter_max_us(s.jitter_max_us);
  m.latency_p50_us(s.latency_p50_us);
  m.latency_p99_us(s.latency_p99_us);
  m.latency_max_us(s.latency_max_us);
  m.watchdog_trips(s.watchdog_trips);
  m.packets_accepted(s.packets_accepted);
  m.packets_rejected(s.packets_rejected);
  m.packets_lost(s.packets_lost);
  m.packets_skipped(s.packets_skipped);
  m.rejected_by_class(s.rejected_by_class);
  m.robot_rejected_commands(s.robot_rejected_commands);
}

}  // namespace

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{
      "TREP-R hardware bridge: the robot's I/O computer (hw_bridge/PROTOCOL.md) behind trep/plant/state and "
      "trep/controller/command (joint rate commands only), with trep/bridge/status and trep/bridge/estop"};
  trep::CommonOptions common;
  trep::add_common_options(app, common);
  std::string device_file = trep::source_path("hw_bridge/device.yaml");
  std::string clock = "realtime", robot, bind;
  trep::plant::PlantNodeOptions options;
  options.source = trep::plant::Source::Hardware;
  trep::plant::DriverOptions& driver = options.driver;
  driver.clock = trep::plant::ClockMode::Realtime;
  driver.initial_mode = trep::model::CommandMode::Velocity;
  trep::hw_bridge::BridgeOptions bridge;
  app.add_option("--device", device_file, "device YAML: addresses, scales, limits, tare, homing (default hw_bridge/device.yaml)")
      ->check(CLI::ExistingFile);
  app.add_option("--robot", robot, "the robot's UDP endpoint HOST:PORT (overrides transport.robot)");
  app.add_option("--bind", bind, "the bridge's UDP endpoint HOST:PORT (overrides transport.bridge)");
  trep::plant::add_plant_node_flags(app, options, clock);
  app.add_option("--connect-timeout", bridge.connect_timeout_s,
                 "seconds to wait for the robot's first sensor packet (default 30)")
      ->check(trep::positive_up_to(trep::kMaxStartTimeoutS, "s"));
  app.add_option("--paced-receive-timeout", bridge.paced_receive_timeout_s,
                 "a paced robot (no clock of its own) is silent after this many seconds (default 5)")
      ->check(trep::positive_up_to(60, "s"));
  app.add_option("--settle", bridge.settle_s, "seconds held at rest after homing, before the run (default 0.5)")
      ->check(trep::finite_in(0, 60, "s"));
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_hw_bridge")) return *code;
  return trep::run_main("trep_hw_bridge", common, [&] {
    const trep::model::TrepModel model = trep::model::load_model(common.model_path());
    trep::plant::finish_plant_node_flags(options, clock, model.control_period_s);
    trep::hw_bridge::load_bridge_device(bridge, model, device_file);
    auto endpoint = [](const char* flag, const std::string& text) {
      try {
        return trep::hw_bridge::parse_endpoint(text);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(fmt::format("{}: {}", flag, e.what()));
      }
    };
    if (!robot.empty()) bridge.device.robot = endpoint("--robot", robot);
    if (!bind.empty()) bridge.device.bridge = endpoint("--bind", bind);
    trep::hw_bridge::BridgeBackend backend(bridge);

    // After every check, before the first DDS thread: they all inherit the policy.
    trep::plant::enter_realtime_scheduling(options);
    trep::dds::Participant participant("trep_hw_bridge", common.dds());
    trep::dds::Writer<trep::BridgeStatus, trep::BridgeStatusPubSubType> status_writer(
        participant, trep::topics::kBridgeStatus.name, trep::topics::kBridgeStatus.writer_profile);
    trep::dds::Reader<trep::EStop, trep::EStopPubSubType> estop_reader(
        participant, trep::topics::kBridgeEstop.name, trep::topics::kBridgeEstop.reader_profile,
        [&](const trep::EStop& m, const auto&) {
          if (m.stop()) {
            backend.estop(m.source());
          } else if (m.reset()) {
            backend.reset_estop(m.source());
          }
        });
    // trep/bridge/status on every transition and at the loop's statistics rate, off the loop's thread.
    std::atomic<bool> publishing{true};
    std::uint64_t status_seq = 0;
    trep::BridgeStatus status_msg;
    auto publish_status = [&](const BridgeStatusSnapshot& s) {
      fill(s, ++status_seq, status_msg);
      status_writer.write(status_msg);
    };
    std::thread status_thread([&] {
      std::uint64_t version = ~0ull;
      while (publishing.load()) {
        backend.wait_status_change(version, std::chrono::milliseconds(100));
        const BridgeStatusSnapshot s = backend.status();
        if (s.version == version) continue;
        version = s.version;
        publish_status(s);
      }
    });
    auto finish = [&] {
      if (!publishing.exchange(false)) return;
      status_thread.join();
      publish_status(backend.status());
      trep::dds::wait_for_acknowledgments(trep::dds::kAcknowledgmentBudget, status_writer);
      spdlog::info("{}", backend.summary());
    };
    options.on_finished = finish;  // after the run, before the DDS teardown
    try {
      const int code = trep::plant::run_plant_node(backend, model.params, options, participant);
      finish();  // an interrupted start-up returns before the run: the status thread ends here then
      return code;
    } catch (...) {
      finish();
      throw;
    }
  });
}
