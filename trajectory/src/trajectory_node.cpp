#include "trep/trajectory/trajectory_node.hpp"

#include <spdlog/spdlog.h>
#include <trepPubSubTypes.h>

#include <condition_variable>
#include <memory>
#include <mutex>

#include "trep/components/convert.hpp"
#include "trep/components/lifecycle.hpp"
#include "trep/components/exit_guard.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/trajectory/plan_message.hpp"
#include "trep/trajectory/trajectory.hpp"

namespace trep::trajectory {

int run_trajectory_node(const model::TrepModel& model, const TrajectoryNodeOptions& options,
                        const dds::DdsOptions& dds_options) {
  auto build = [&](const model::Vec2& start) {
    Plan plan = options.plan_file.empty()
                    ? circle_scenario(start, model.circle, options.radius_m.value_or(model.circle.radius_m))
                    : load_plan(options.plan_file, start);
    check_reach(model.params, plan);
    return plan;
  };
  // Validate the plan from the model's initial tip before joining the graph, so a bad file or an
  // unreachable circle fails at start-up naming its source.
  if (options.plan_file.empty()) {
    try {
      checked_circle(model, options.radius_m.value_or(model.circle.radius_m));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(options.radius_source + ": " + e.what());
    }
  } else {
    try {
      build(model::tip_position(model.params, model.initial_state.base_x_m, model.initial_state.q));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(options.plan_file + ": " + e.what());
    }
  }

  dds::Participant participant("trep_trajectory", dds_options);
  lifecycle::Reporter lifecycle(participant, participant.name());
  dds::Writer<TrajectoryPlan, TrajectoryPlanPubSubType> writer(participant, topics::kTrajectory.name,
                                                               topics::kTrajectory.writer_profile);
  std::mutex mutex;
  bool published = false;
  auto publish = [&](const model::Vec2& start, double t_origin_s) {
    Plan plan = build(start);
    plan.t_origin_s = t_origin_s;
    writer.write(to_message(plan, 1));
    spdlog::info("published plan '{}' from tip [{:.5f}, {:.5f}] m at plant time {:.6f} s: {} segments, {:.3f} s",
                 plan.name, start.x(), start.y(), t_origin_s, plan.segments.size(), plan.end_time_s());
  };

  if (options.start_from_model) {
    // Anchored at no state: the plan starts at plant time 0.
    publish(model::tip_position(model.params, model.initial_state.base_x_m, model.initial_state.q), 0.0);
    lifecycle.report(LifecycleState::LIFECYCLE_RUNNING, "plan published");
    Shutdown::wait();
    exit_if_teardown_hangs(0);
    return 0;
  }
  std::condition_variable anchored;
  bool failed = false;
  std::uint64_t rejected_states = 0;  // non-finite: no plan is anchored at them
  bool claimed = false;  // a listener call is anchoring the plan (outside the lock)
  auto state_reader = std::make_unique<dds::Reader<PlantState, PlantStatePubSubType>>(
      participant, topics::kPlantState.name, topics::kPlantState.reader_profile, [&](const PlantState& msg, const auto&) {
        {
          std::lock_guard<std::mutex> lock(mutex);
          if (claimed || failed) return;
          if (!convert::all_finite(msg)) {
            if (rejected_states++ == 0)
              spdlog::warn("{}: a state with a non-finite value cannot anchor the plan: waiting for the next (counted)",
                           dds::kPlantStateTopic);
            return;
          }
          claimed = true;
        }
        // No lock held across the write: in a composed deployment the controller's and the plant's
        // plan listeners run inside it (intra-process delivery, this thread).
        bool ok = true;
        try {
          const model::RobotState s = convert::to_robot_state(msg);
          publish(model::tip_position(model.params, s.base_x_m, s.q), msg.stamp_s());
        } catch (const std::exception& e) {
          // From a plant state the start-up check did not foresee: no plan rather than a wrong one.
          spdlog::error("{}: no plan from the first state: {}", dds::kPlantStateTopic, e.what());
          ok = false;
        }
        {
          std::lock_guard<std::mutex> lock(mutex);
          (ok ? published : failed) = true;
        }
        if (!ok) Shutdown::request();
        anchored.notify_all();
      });
  spdlog::info("waiting for the first plant state to anchor the plan at the tip");
  lifecycle.report(LifecycleState::LIFECYCLE_READY, "waiting for the first plant state to anchor the plan");
  {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                                  std::chrono::duration<double>(options.start_timeout_s));
    std::unique_lock<std::mutex> lock(mutex);
    while (!published && !Shutdown::requested()) {
      if (std::chrono::steady_clock::now() >= deadline) {
        spdlog::error("no plant state on {} within {} s (--start-timeout): no plan was published",
                      dds::kPlantStateTopic, options.start_timeout_s);
        failed = true;
        break;
      }
      anchored.wait_for(lock, std::chrono::milliseconds(50));
    }
    if (failed) {
      lifecycle.report(LifecycleState::LIFECYCLE_FAILED, "no plan was published: no usable first plant state");
      exit_if_teardown_hangs(2);
      return 2;
    }
  }
  // The plan is out: stop receiving states, every one would cost the graph a wake-up here.
  state_reader.reset();
  lifecycle.report(LifecycleState::LIFECYCLE_RUNNING, "plan published");
  Shutdown::wait();
  lifecycle.report(LifecycleState::LIFECYCLE_STOPPING);
  // The reader is gone: nothing writes these any more.
  spdlog::info("stopping: {}, {} non-finite states rejected{}", published ? "plan published" : "no plan published",
               rejected_states, dds::undecodable_note());
  exit_if_teardown_hangs(0);
  return 0;
}

}  // namespace trep::trajectory
