// trep_composed: trajectory, controller and the simulated plant (and optionally the logger) as
// components of one process, like ROS 2's component containers (see trep/composed/container.hpp).
// Each component is a subcommand taking exactly the flags of its process:
//   trep_composed [logger FLAGS] trajectory FLAGS controller FLAGS plant_sim FLAGS
#include <fastdds/dds/log/Log.hpp>
#include <spdlog/pattern_formatter.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>

#include "trep/components/app.hpp"
#include "trep/components/dds.hpp"
#include "trep/components/exit_guard.hpp"
#include "trep/components/log.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/composed/container.hpp"
#include "trep/controller/controller_app.hpp"
#include "trep/logger/logger_app.hpp"
#include "trep/plant_sim/plant_sim_app.hpp"
#include "trep/trajectory/trajectory_app.hpp"

namespace {

using namespace std::chrono_literals;
using trep::composed::ComponentEnd;

// The component a thread runs, for the log lines ("[trep_controller]"); DDS's own threads, and
// listeners called in a writer's thread, show that thread's component.
thread_local const char* t_component = "trep_composed";

class ComponentFlag : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg&, const std::tm&, spdlog::memory_buf_t& dest) override {
    const std::string_view name(t_component);
    dest.append(name.data(), name.data() + name.size());
  }
  std::unique_ptr<custom_flag_formatter> clone() const override { return std::make_unique<ComponentFlag>(); }
};

// A one-shot latch: the logger's stop, after every other component ended.
class Latch {
 public:
  void set() {
    std::lock_guard<std::mutex> lock(mutex_);
    set_ = true;
    changed_.notify_all();
  }
  bool wait_for(std::chrono::nanoseconds timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, timeout, [this] { return set_; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  bool set_ = false;
};

struct Component {
  const trep::composed::ComponentKind* kind;
  CLI::App* command = nullptr;
  trep::CommonOptions common;
  std::function<int()> run;
  std::thread thread;
  std::shared_ptr<std::atomic<bool>> done = std::make_shared<std::atomic<bool>>(false);
};

}  // namespace

int main(int argc, char** argv) {
  trep::Shutdown::install();
  trep::leave_teardown_guard_to_container();
  CLI::App app{
      "TREP-R composed deployment: trajectory, controller and the simulated plant (and optionally the logger) as "
      "components of one process, each with its own participant, over the graph's topics (Fast DDS delivers "
      "intra-process). Each component is a subcommand with its process's flags, e.g.\n"
      "  trep_composed logger --out run.mcap trajectory --radius 0.07 controller --law pivs plant_sim --clock lockstep"};
  app.require_subcommand(0, 4);  // which are missing is said below
  std::vector<std::unique_ptr<Component>> components;
  trep::trajectory::TrajectoryNodeOptions trajectory;
  trep::controller::ControllerFlags controller;
  trep::plant_sim::PlantSimFlags plant;
  trep::logger::LoggerFlags logger;
  Latch logger_stop;
  for (const auto& kind : trep::composed::kComponents) {
    auto c = std::make_unique<Component>();
    c->kind = &kind;
    const std::string key = kind.key;
    c->command = app.add_subcommand(key, fmt::format("the {} component ({}'s flags)", key, kind.participant));
    trep::add_common_options(*c->command, c->common);
    Component& self = *c;
    if (key == "trajectory") {
      trep::trajectory::add_trajectory_flags(*c->command, trajectory);
      c->run = [&] { return trep::trajectory::run_trajectory(self.common, trajectory); };
    } else if (key == "controller") {
      trep::controller::add_controller_flags(*c->command, controller);
      c->run = [&] { return trep::controller::run_controller(self.common, controller); };
    } else if (key == "plant_sim") {
      trep::plant_sim::add_plant_sim_flags(*c->command, plant);
      c->run = [&] { return trep::plant_sim::run_plant_sim(self.common, plant, *self.command); };
    } else {
      trep::logger::add_logger_flags(*c->command, logger);
      c->run = [&] {
        trep::logger::RecorderOptions options = trep::logger::recorder_options(logger);
        options.wait_for_stop = [&](std::chrono::nanoseconds t) { return logger_stop.wait_for(t); };
        return trep::logger::run_recorder(options, self.common.dds());
      };
    }
    components.push_back(std::move(c));
  }
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_composed")) return *code;
  std::vector<std::string> missing;
  for (const auto& c : components)
    if (c->kind->required && !c->command->parsed()) missing.push_back(c->kind->key);
  if (!missing.empty()) {
    std::fprintf(stderr, "trep_composed: error: missing component%s: %s (trajectory, controller and plant_sim are required; see --help)\n",
                 missing.size() > 1 ? "s" : "", fmt::format("{}", fmt::join(missing, ", ")).c_str());
    return 2;
  }
  components.erase(std::remove_if(components.begin(), components.end(), [](const auto& c) { return !c->command->parsed(); }),
                   components.end());

  // One log for all, each line naming its component; the most verbose level any component asks for.
  std::string level;
  for (const auto& c : components) {
    const std::string& l = c->common.log_level;
    if (!l.empty() && (level.empty() || spdlog::level::from_str(l) < spdlog::level::from_str(level))) level = l;
  }
  trep::log::init("trep_composed", level);
  auto formatter = std::make_unique<spdlog::pattern_formatter>();
  formatter->add_flag<ComponentFlag>('*').set_pattern("[%H:%M:%S.%e] [%*] %^%l%$: %v");
  spdlog::default_logger()->set_formatter(std::move(formatter));

  // Every generated type's constructor registers all types with Fast DDS's TypeObjectFactory,
  // whose singleton and maps are not made for a first use from several threads at once: done
  // here, before any component thread (the suspect of the container's rare start-up SIGSEGV).
  trep::dds::register_idl_types();

  std::mutex mutex;
  std::condition_variable ended;
  std::vector<ComponentEnd> ends;
  for (auto& c : components) {
    c->thread = std::thread([&, comp = c.get()] {
      t_component = comp->kind->participant;
      ComponentEnd end;
      end.key = comp->kind->key;
      try {
        end.code = comp->run();
      } catch (const std::exception& e) {
        end.code = 2;
        end.error = e.what();
        // The component stops the container, named (the others see the stop request).
        std::fprintf(stderr, "trep_composed: %s: error: %s\n", comp->kind->key, e.what());
      }
      end.before_stop = !trep::Shutdown::requested();
      {
        std::lock_guard<std::mutex> lock(mutex);
        ends.push_back(end);
        *comp->done = true;
      }
      ended.notify_all();
    });
  }
  // Until the plant ends the run, a component fails, or Ctrl-C.
  {
    std::unique_lock<std::mutex> lock(mutex);
    while (ends.empty() && !trep::Shutdown::requested()) ended.wait_for(lock, 20ms);
  }
  trep::Shutdown::request();
  // A Fast DDS teardown that hangs (exit_guard.hpp) must not hold the container for ever. Detached:
  // it shares only what outlives main (the components' done flags).
  std::vector<std::pair<std::string, std::shared_ptr<std::atomic<bool>>>> flags;
  for (const auto& c : components) flags.emplace_back(c->kind->key, c->done);
  std::thread([flags] {
    std::this_thread::sleep_for(15s);
    std::string waiting;
    for (const auto& [key, done] : flags)
      if (!*done) waiting += (waiting.empty() ? "" : ", ") + key;
    std::fprintf(stderr, "trep_composed: warning: %s still tearing down after 15 s (Fast DDS 2.9 writer deletion); exiting\n",
                 waiting.c_str());
    std::fflush(stdout);
    std::fflush(stderr);
    _exit(1);
  }).detach();
  // The plant stops first, then the controller and the trajectory; the logger last, with everything recorded.
  for (const bool last : {false, true}) {
    if (last) logger_stop.set();
    for (auto it = components.rbegin(); it != components.rend(); ++it)
      if ((*it)->kind->stops_last == last) (*it)->thread.join();
  }
  trep::composed::Outcome outcome = trep::composed::container_outcome(ends);
  if (outcome.code == 0 && trep::dds::listener_exceptions() > 0)
    outcome = {2, fmt::format("{} exceptions in DDS listeners", trep::dds::listener_exceptions())};
  // Errors were printed by their thread already; the rest is said here.
  bool printed = false;
  for (const ComponentEnd& e : ends) printed = printed || (!e.error.empty() && outcome.message == e.key + ": error: " + e.error);
  if (!outcome.message.empty() && !printed) std::fprintf(stderr, "trep_composed: error: %s\n", outcome.message.c_str());
  spdlog::default_logger()->flush();
  eprosima::fastdds::dds::Log::Flush();
  return outcome.code;
}
