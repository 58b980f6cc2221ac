#include "trep/controller/controller_node.hpp"

#include <spdlog/spdlog.h>
#include <trepPubSubTypes.h>

#include <fmt/format.h>

#include <cmath>
#include <deque>
#include <mutex>
#include <stdexcept>
#include <optional>

#include "trep/components/convert.hpp"
#include "trep/components/exit_guard.hpp"
#include "trep/components/lifecycle.hpp"
#include "trep/components/shm_files.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/trajectory/plan_message.hpp"

namespace trep::controller {

struct ControllerNode::Impl {
  Impl(const model::ModelParams& p, const ControllerNodeOptions& o, const dds::DdsOptions& d)
      : params(p),
        options(o),
        base_estimator(o.base_estimator),
        participant(dds::kControllerParticipant, d),
        lifecycle(participant, dds::kControllerParticipant),
        command_writer(participant, topics::kCommand.name, topics::kCommand.writer_profile),
        diagnostics_writer(participant, topics::kDiagnostics.name, topics::kDiagnostics.writer_profile),
        estimate_writer(participant, topics::kBaseEstimate.name, topics::kBaseEstimate.writer_profile),
        plan_reader(participant, topics::kTrajectory.name, topics::kTrajectory.reader_profile,
                    [this](const TrajectoryPlan& msg, const auto&) { on_plan(msg); }),
        state_reader(participant, topics::kPlantState.name, topics::loop_reader_profile(o.loop_transport),
                     [this](const PlantState& msg, const auto&) { on_state(msg); }) {
    diagnostics.law(law_name(options.law));
    diagnostics.b_b(law_b_b(options.law, options.params));
  }

  void on_plan(const TrajectoryPlan& msg) {
    std::unique_lock<std::mutex> lock(mutex);
    if (rejected_plans > 0) return;
    try {
      plan = trajectory::from_message(msg);
    } catch (const std::exception& e) {
      // A robot must not move on a plan it cannot trust: no more answers, and the process stops.
      ++rejected_plans;
      plan.reset();
      pending_states.clear();
      spdlog::error("{}: rejected the plan, stopping: {}", dds::kTrajectoryTopic, e.what());
      Shutdown::request();
      return;
    }
    spdlog::info("trajectory plan '{}' received: {} segments from plant time {:.6f} s, {:.3f} s long", plan->name,
                 plan->segments.size(), plan->t_origin_s, plan->end_time_s());
    answer_pending(lock);
  }

  // Answers are computed under the lock and written without it: in a composed deployment a write
  // runs its readers' listeners in this thread (intra-process delivery). One thread at a time
  // answers (`answering`, not a lock held across the writes); states that arrive meanwhile queue
  // up and the answering thread drains them, in order.
  bool can_answer() const { return plan && ready && rejected_plans == 0; }

  // `lock` holds `mutex`; returns with it held.
  void answer_pending(std::unique_lock<std::mutex>& lock) {
    if (!can_answer() || answering) return;
    answering = true;
    drain(lock);
    answering = false;
  }

  void drain(std::unique_lock<std::mutex>& lock) {
    while (!pending_states.empty() && can_answer()) {
      const PlantState next = pending_states.front();
      pending_states.pop_front();
      answer(next, lock);
    }
  }

  void on_state(const PlantState& msg) {
    std::unique_lock<std::mutex> lock(mutex);
    if (rejected_plans > 0) return;
    if (!convert::all_finite(msg)) {
      // No answer: the plant's watchdog (or its command timeout) stops the robot if no valid state follows.
      if (rejected_states++ == 0)
        spdlog::warn("{}: a state with a non-finite value was not answered (counted from here on)", dds::kPlantStateTopic);
      return;
    }
    if (!can_answer() || answering) {
      // Answered as soon as the plan and the readers are there: in lockstep the plant waits for it;
      // in real time the plant may already tick, and every state still gets its answer (late).
      // Or another thread is answering: it answers this one next.
      pending_states.push_back(msg);
      return;
    }
    answering = true;
    answer(msg, lock);
    drain(lock);
    answering = false;
  }

  // Computes the answer under `lock` (held on entry and on return), then writes it without.
  void answer(const PlantState& msg, std::unique_lock<std::mutex>& lock) {
    // A state the plant sent again (its answer was lost, or late): the same command again, the law
    // and the estimator not stepped twice. (A writer's samples arrive in order, best-effort too.)
    if (answered > 0 && msg.seq() == command.seq()) {
      ++repeated_answers;
      lock.unlock();
      command_writer.write(command);
      lock.lock();
      return;
    }
    const model::RobotState state = convert::to_robot_state(msg);
    const double plan_time_s = msg.stamp_s() - plan->t_origin_s;
    const TaskReference ref = trajectory::evaluate(*plan, plan_time_s);
    compute_command(options.law, params, options.params, state, msg.base_ddx_m_s2(), ref, out);
    const LawDiagnostics& d = out.diag;
    if (d.nonfinite_guard) ++guard_count;

    command.seq(msg.seq());
    command.stamp_s(msg.stamp_s());
    command.mode(out.mode == CommandMode::Velocity ? COMMAND_VELOCITY : COMMAND_TORQUE);
    command.tau(convert::to_array(out.tau));
    command.dq_ref(convert::to_array(out.dq_ref));

    diagnostics.seq(msg.seq());
    diagnostics.stamp_s(msg.stamp_s());
    diagnostics.plan_time_s(plan_time_s);
    diagnostics.x_d(convert::to_array(ref.x_d));
    diagnostics.v_d(convert::to_array(ref.v_d));
    diagnostics.a_d(convert::to_array(ref.a_d));
    diagnostics.x(convert::to_array(d.x));
    diagnostics.tip_error(convert::to_array(d.tip_error));
    diagnostics.base_x_m(state.base_x_m);
    diagnostics.ddq(msg.ddq());
    diagnostics.tau(convert::to_array(out.tau));
    diagnostics.dq_ref(convert::to_array(out.dq_ref));
    diagnostics.tau_applied(msg.tau_applied());
    diagnostics.plant_safe_stop(msg.safe_stop());
    diagnostics.det_jjt(d.det_jjt);
    diagnostics.det_jvs(d.det_jvs);
    diagnostics.null_space_dir(convert::to_array(d.null_space_dir));
    diagnostics.added_damping_kg_s(d.added_damping_kg_s);
    diagnostics.reactionless_kg_m_s(d.reactionless_kg_m_s);
    diagnostics.sigma_min_m(d.sigma_min_m);
    diagnostics.qdd_ref(convert::to_array(out.qdd_ref));
    diagnostics.torque_saturated(d.torque_saturated);
    diagnostics.rate_saturated(d.rate_saturated);
    diagnostics.nonfinite_guard(d.nonfinite_guard);
    diagnostics.damping_nonpositive(d.damping_nonpositive);
    diagnostics.singular_guard(d.singular_guard);
    diagnostics.scvs_switched(d.scvs_switched);
    diagnostics.guard_count(guard_count);

    base_estimator.update(params, state, convert::to_vec3(msg.ddq()), msg.base_ddx_m_s2(), msg.seq());
    const bool estimate_due = msg.seq() % kEstimatePeriods == kEstimatePeriods - 1;
    if (estimate_due) fill_estimate(msg);
    ++answered;
    // Only the answering thread touches the messages: they need no lock while they go out.
    lock.unlock();
    command_writer.write(command);
    diagnostics_writer.write(diagnostics);
    if (estimate_due) estimate_writer.write(estimate);
    lock.lock();
  }

  // The base estimate goes out at 10 Hz: it changes slowly and every sample costs the graph.
  static constexpr std::uint64_t kEstimatePeriods = 100;

  void fill_estimate(const PlantState& msg) {
    const BaseEstimate e = base_estimator.estimate(params);
    estimate.seq(msg.seq());
    estimate.stamp_s(msg.stamp_s());
    estimate.stiffness_n_m(e.stiffness_n_m);
    estimate.damping_n_s_m(e.damping_n_s_m);
    estimate.natural_frequency_hz(e.natural_frequency_hz);
    estimate.damping_ratio(e.damping_ratio);
    estimate.samples(e.samples);
    estimate.valid(e.valid);
  }

  const model::ModelParams params;
  const ControllerNodeOptions options;
  std::mutex mutex;
  std::optional<trajectory::Plan> plan;
  bool ready = false;
  bool answering = false;  // a thread is answering (see answer_pending)
  std::deque<PlantState> pending_states;
  LawOutput out;
  JointCommand command;
  ControllerDiagnostics diagnostics;
  BaseEstimator base_estimator;
  trep::BaseEstimate estimate;
  std::uint64_t guard_count = 0;
  std::uint64_t rejected_plans = 0;
  std::uint64_t rejected_states = 0;  // non-finite, never answered
  std::uint64_t answered = 0;
  std::uint64_t repeated_answers = 0;  // to states sent again
  // Declaration order = construction order: writers exist before readers can call back.
  dds::Participant participant;
  lifecycle::Reporter lifecycle;
  dds::Writer<JointCommand, JointCommandPubSubType> command_writer;
  dds::Writer<ControllerDiagnostics, ControllerDiagnosticsPubSubType> diagnostics_writer;
  dds::Writer<trep::BaseEstimate, BaseEstimatePubSubType> estimate_writer;
  dds::Reader<TrajectoryPlan, TrajectoryPlanPubSubType> plan_reader;
  dds::Reader<PlantState, PlantStatePubSubType> state_reader;
};

ControllerNode::ControllerNode(const model::ModelParams& params, const ControllerNodeOptions& options,
                               const dds::DdsOptions& dds)
    : impl_(std::make_unique<Impl>(params, options, dds)) {}

ControllerNode::~ControllerNode() = default;

int ControllerNode::run() {
  return impl_->lifecycle.run([this] { return run_answering(); });
}

int ControllerNode::run_answering() {
  Impl& impl = *impl_;
  impl.lifecycle.report(LifecycleState::LIFECYCLE_READY, "waiting for the plant, its state and the plan");
  const auto timeout = std::chrono::milliseconds(std::llround(impl.options.start_timeout_s * 1000));
  // Bounded and Ctrl-C aware, as the plant's wait for the graph.
  // Named, not only counted: a tool's reader (trep-topic) must not stand in for the logger's.
  auto missing = [&] {
    std::vector<std::string> out;
    for (const auto& [topic, matched] :
         {std::pair{&topics::kCommand, impl.command_writer.matched_participants()},
          std::pair{&topics::kDiagnostics, impl.diagnostics_writer.matched_participants()},
          std::pair{&topics::kBaseEstimate, impl.estimate_writer.matched_participants()}})
      for (const std::string& peer : dds::peers_not_matched(*topic, impl.options.peers, matched))
        out.push_back(fmt::format("{} on {}", peer, topic->name));
    return out;
  };
  const WaitOutcome matched = wait_until(
      [&] {
        return impl.command_writer.matched() >= impl.options.command_readers &&
               impl.diagnostics_writer.matched() >= impl.options.diagnostics_readers &&
               impl.estimate_writer.matched() >= impl.options.estimate_readers && missing().empty();
      },
      timeout);
  if (matched == WaitOutcome::Shutdown) {
    std::lock_guard<std::mutex> lock(impl.mutex);
    if (impl.rejected_plans > 0) {
      impl.lifecycle.report(LifecycleState::LIFECYCLE_FAILED, fmt::format("{} malformed plans refused", impl.rejected_plans));
      return 2;
    }
    spdlog::info("interrupted while waiting for the graph");
    return 0;
  }
  if (matched == WaitOutcome::TimedOut) {
    const std::vector<std::string> absent = missing();
    throw std::runtime_error(fmt::format("{} of {} command readers and {} of {} diagnostics readers matched within {} s{}",
                                         impl.command_writer.matched(), impl.options.command_readers,
                                         impl.diagnostics_writer.matched(), impl.options.diagnostics_readers,
                                         impl.options.start_timeout_s,
                                         (absent.empty() ? std::string() : fmt::format("; not matched: {}", fmt::join(absent, ", "))) +
                                             replaced_ports_note()));
  }
  {
    std::unique_lock<std::mutex> lock(impl.mutex);
    impl.ready = true;
    impl.answer_pending(lock);
  }
  spdlog::info("law {} (b_b = {}): answering plant states{}", law_name(impl.options.law), impl.diagnostics.b_b(),
               impl.options.params.friction.valid ? " (with the identified friction model)" : "");
  impl.lifecycle.report(LifecycleState::LIFECYCLE_RUNNING, fmt::format("answering with {}", law_name(impl.options.law)));
  Shutdown::wait();
  impl.lifecycle.report(LifecycleState::LIFECYCLE_STOPPING);
  // Every reliable reader (plant, logger) gets what was written before this process goes away.
  if (!dds::wait_for_acknowledgments(dds::kAcknowledgmentBudget, impl.command_writer, impl.diagnostics_writer,
                                     impl.estimate_writer))
    spdlog::warn("some readers did not acknowledge the last samples within {} ms", dds::kAcknowledgmentBudget.count());
  const BaseEstimate e = impl.base_estimator.estimate(impl.params);
  spdlog::info("base estimate: K_b {:.1f} N/m, D_b {:.3f} N s/m: {:.4f} Hz, damping ratio {:.4f} ({} samples{})",
               e.stiffness_n_m, e.damping_n_s_m, e.natural_frequency_hz, e.damping_ratio, e.samples,
               e.valid ? "" : ", not yet valid");
  std::lock_guard<std::mutex> lock(impl.mutex);
  spdlog::info("stopping: answered {} states, {} guard activations, {} non-finite states rejected, {} resent states answered "
               "again{}",
               impl.answered, impl.guard_count, impl.rejected_states, impl.repeated_answers, dds::undecodable_note());
  const int code = impl.rejected_plans > 0 ? 2 : 0;
  if (code != 0) impl.lifecycle.report(LifecycleState::LIFECYCLE_FAILED, fmt::format("{} malformed plans refused", impl.rejected_plans));
  exit_if_teardown_hangs(code);
  return code;
}

}  // namespace trep::controller
