#include "trep/scene/scene_node.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <foxglovePubSubTypes.h>
#include <spdlog/spdlog.h>
#include <trepPubSubTypes.h>

#include <atomic>
#include <mutex>

#include "trep/components/lifecycle.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/components/topics.hpp"
#include "trep/scene/scene_message.hpp"
#include "trep/trajectory/plan_message.hpp"

namespace trep::scene {

namespace {
// fastddsgen's bound of foxglove::SceneUpdate counts every unbounded sequence at 100 elements,
// nested: 143 MB. Fast DDS sizes a writer's preallocated history by the type's bound; this one is
// set to what the updates of this trep_scene need (a larger one still goes out: the pool grows).
class SceneUpdateType : public foxglove::SceneUpdatePubSubType {
 public:
  explicit SceneUpdateType(std::uint32_t bytes) { m_typeSize = bytes; }
};
}  // namespace

int run_scene(const model::ModelParams& params, const SceneOptions& options, const dds::DdsOptions& dds_options) {
  dds::Participant participant("trep_scene", dds_options);
  lifecycle::Reporter lifecycle(participant, participant.name());
  return lifecycle.run([&] {
    std::mutex mutex;
    SceneBuilder builder(params, SceneLook{}, options.path_points);
    foxglove::SceneUpdate update;
    // Atomics, so that the stop never waits for a write in flight (one to a killed reader's port
    // blocks up to a second in Fast DDS's port health check).
    std::atomic<std::uint64_t> published{0}, unwritten{0}, last_seq{0};
    std::atomic<std::int64_t> build_ns{0}, write_ns{0};
    std::atomic<bool> stopping{false};
    dds::Writer<foxglove::SceneUpdate, foxglove::SceneUpdatePubSubType> writer(
        participant, topics::kScene.name, topics::kScene.writer_profile,
        new SceneUpdateType(update_bytes_bound(options.path_points, static_cast<std::size_t>(options.reference_points))));
    dds::Reader<TrajectoryPlan, TrajectoryPlanPubSubType> plan_reader(
        participant, topics::kTrajectory.name, topics::kTrajectory.reader_profile,
        [&](const TrajectoryPlan& message, const eprosima::fastdds::dds::SampleInfo&) {
          try {
            const trajectory::Plan plan = trajectory::from_message(message);
            std::lock_guard<std::mutex> lock(mutex);
            builder.set_reference(sample_reference(plan, options.reference_points));
          } catch (const std::invalid_argument& e) {
            spdlog::warn("scene: plan {} not drawn: {}", message.plan_id(), e.what());
          }
        });
    // Best-effort, as the live view's: a state the scene misses is one frame less, never a wait.
    dds::Reader<PlantState, PlantStatePubSubType> state_reader(
        participant, topics::kPlantState.name, dds::kStreamBestEffortReaderProfile,
        [&](const PlantState& s, const eprosima::fastdds::dds::SampleInfo&) {
          if (s.seq() % options.every != 0 || stopping) return;
          std::lock_guard<std::mutex> lock(mutex);
          const auto t0 = std::chrono::steady_clock::now();
          builder.build({s.seq(), s.stamp_s(), s.base_x_m(), model::Vec3(s.q()[0], s.q()[1], s.q()[2])}, update);
          const auto t1 = std::chrono::steady_clock::now();
          if (writer.write(update)) {
            ++published;
          } else {
            ++unwritten;
          }
          last_seq = s.seq();
          build_ns += std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count();
          write_ns += std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t1).count();
        });
    // The logger (and the live view) record from the first update: their readers match before READY.
    auto missing = [&] { return dds::peers_not_matched(topics::kScene, options.peers, writer.matched_participants()); };
    const WaitOutcome matched = wait_until([&] { return missing().empty(); },
                                           std::chrono::milliseconds(std::llround(options.start_timeout_s * 1000)));
    if (matched == WaitOutcome::Shutdown) return 0;
    if (matched == WaitOutcome::TimedOut)
      throw std::runtime_error(fmt::format("readers of {} not matched within {} s: {}", topics::kScene.name,
                                           options.start_timeout_s, fmt::join(missing(), ", ")));
    spdlog::info("scene: an update on {} every {} plant states, tip path of {} points", topics::kScene.name, options.every,
                 options.path_points);
    lifecycle.report(LifecycleState::LIFECYCLE_READY, fmt::format("drawing every {} states", options.every));
    Shutdown::wait();
    stopping = true;
    lifecycle.report(LifecycleState::LIFECYCLE_STOPPING, "drawing no more");
    const double n = std::max<double>(1.0, static_cast<double>(published.load() + unwritten.load()));
    spdlog::info("scene: {} updates published, last seq {}; per update {:.0f} us to build, {:.0f} us to write", published.load(),
                 last_seq.load(), static_cast<double>(build_ns.load()) / n / 1e3, static_cast<double>(write_ns.load()) / n / 1e3);
    dds::wait_for_acknowledgments(dds::kAcknowledgmentBudget, writer);
    lifecycle.report(LifecycleState::LIFECYCLE_FINISHED,
                     fmt::format("{} scene updates published{}", published.load(),
                                 unwritten.load() == 0 ? std::string() : fmt::format(", {} not written", unwritten.load())));
    return 0;
  });
}

}  // namespace trep::scene
