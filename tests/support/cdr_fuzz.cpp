#include "cdr_fuzz.hpp"

#include <cstring>
#include <limits>
#include <stdexcept>

#include "trep/components/dds.hpp"

namespace trep::test_support {

const char* to_string(Mutation m) {
  switch (m) {
    case Mutation::Truncate: return "truncated";
    case Mutation::BitFlips: return "bit flips";
    case Mutation::HugeLength: return "huge length prefix";
    case Mutation::NonFinite: return "NaN/inf double";
    case Mutation::BadEnum: return "enum out of range";
    case Mutation::BadBool: return "bool out of range";
    case Mutation::RandomBytes: return "random bytes";
    case Mutation::TrailingBytes: return "trailing bytes";
  }
  return "?";
}

namespace {

constexpr std::size_t kHeader = 4;  // encapsulation; CDR alignment counts from its end

void put_u32(Bytes& b, std::size_t at, std::uint32_t v) {
  if (at + 4 <= b.size()) std::memcpy(b.data() + at, &v, 4);
}

}  // namespace

Bytes PayloadFuzzer::mutate(const Bytes& valid, const PayloadLayout& layout, Mutation& kind) {
  kind = static_cast<Mutation>(pick(0, kMutationKinds - 1));
  // Targeted mutations of a type without such fields become bit flips.
  if ((kind == Mutation::BadEnum && layout.enums.empty()) || (kind == Mutation::BadBool && layout.bools.empty()))
    kind = Mutation::BitFlips;
  Bytes b = valid;
  auto any = [&](const std::vector<std::size_t>& offsets) { return offsets[pick(0, offsets.size() - 1)]; };
  auto slot = [&](std::size_t align) { return kHeader + align * pick(0, (b.size() - kHeader) / align - 1); };
  switch (kind) {
    case Mutation::Truncate: b.resize(pick(1, b.size() - 1)); break;
    case Mutation::BitFlips:
      for (std::size_t n = pick(1, 8); n > 0; --n) b[pick(0, b.size() - 1)] ^= static_cast<std::uint8_t>(1u << pick(0, 7));
      break;
    case Mutation::HugeLength: {
      static constexpr std::uint32_t kHuge[] = {0xFFFFFFFFu, 0x7FFFFFFFu, 0x10000000u, 0x00FFFFFFu, 0x00010000u};
      const std::size_t at = !layout.lengths.empty() && pick(0, 3) != 0 ? any(layout.lengths) : slot(4);
      put_u32(b, at, kHuge[pick(0, std::size(kHuge) - 1)]);
      break;
    }
    case Mutation::NonFinite: {
      static constexpr double kBad[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                                        -std::numeric_limits<double>::infinity(),
                                        std::numeric_limits<double>::signaling_NaN()};
      for (std::size_t n = pick(1, 3); n > 0; --n) {
        const std::size_t at = slot(8);
        if (at + 8 <= b.size()) std::memcpy(b.data() + at, &kBad[pick(0, std::size(kBad) - 1)], 8);
      }
      break;
    }
    case Mutation::BadEnum: {
      static constexpr std::uint32_t kOutOfRange[] = {5, 7, 1000, 0x80000000u, 0xFFFFFFFFu};
      put_u32(b, any(layout.enums), kOutOfRange[pick(0, std::size(kOutOfRange) - 1)]);
      break;
    }
    case Mutation::BadBool: b[any(layout.bools)] = static_cast<std::uint8_t>(pick(2, 255)); break;
    case Mutation::RandomBytes: {
      b.resize(pick(1, 2 * valid.size()));
      for (auto& byte : b) byte = static_cast<std::uint8_t>(pick(0, 255));
      // Half of them past the header check, into the fields.
      if (b.size() >= kHeader && pick(0, 1) == 0) std::copy(valid.begin(), valid.begin() + kHeader, b.begin());
      break;
    }
    case Mutation::TrailingBytes:
      for (std::size_t n = pick(1, 2048); n > 0; --n) b.push_back(static_cast<std::uint8_t>(pick(0, 255)));
      break;
  }
  return b;
}

Bytes as_received(const Bytes& sent) {
  Bytes b = sent;
  b.resize((b.size() + 3) / 4 * 4, 0);
  return b;
}

std::size_t field_offset(const Bytes& a, const Bytes& b, std::size_t align) {
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    if (a[i] != b[i]) return kHeader + (i - kHeader) / align * align;
  throw std::logic_error("the two samples serialize the same");
}

PlantState valid_state(std::uint64_t seq) {
  PlantState s;
  s.seq(seq);
  s.stamp_s(1e-3 * static_cast<double>(seq));
  s.q({0.6, 0.9, 0.7});
  return s;
}

JointCommand valid_command(std::uint64_t seq) {
  JointCommand c;
  c.seq(seq);
  c.stamp_s(1e-3 * static_cast<double>(seq));
  c.mode(COMMAND_TORQUE);
  c.tau({0.01, -0.01, 0.005});
  return c;
}

TrajectoryPlan valid_plan(double t_origin_s) {
  TrajectoryPlan plan;
  plan.plan_id(1);
  plan.name("fuzz");
  plan.t_origin_s(t_origin_s);
  TrajectorySegment hold;
  hold.kind(SEGMENT_HOLD);
  hold.duration_s(0.05);
  hold.start({0.5, 0.3});
  hold.end({0.5, 0.3});
  TrajectorySegment line = hold;
  line.kind(SEGMENT_LINE);
  line.t_start_s(0.05);
  line.duration_s(0.4);
  line.end({0.52, 0.3});
  plan.segments({hold, line});
  return plan;
}

namespace {

template <class Msg, class PubSubType>
FuzzTopic topic_of(const char* topic, const char* type_name, const char* writer_profile, const Msg& valid,
                   PayloadLayout layout) {
  return {topic, type_name, writer_profile, serialize<PubSubType>(valid), std::move(layout), [](const Bytes& bytes) {
            Msg out;
            return decodes<PubSubType>(bytes, out);
          }};
}

// The offset of the field `change` alters in a copy of `base`.
template <class PubSubType, class Msg, class Change>
std::size_t offset_of(const Msg& base, std::size_t align, Change change) {
  Msg changed = base;
  change(changed);
  return field_offset(serialize<PubSubType>(base), serialize<PubSubType>(changed), align);
}

}  // namespace

std::vector<FuzzTopic> fuzz_topics() {
  std::vector<FuzzTopic> topics;
  {
    const PlantState s = valid_state(1);
    PayloadLayout l;
    l.enums = {offset_of<PlantStatePubSubType>(s, 4, [](auto& m) { m.source(PLANT_HARDWARE); })};
    l.bools = {offset_of<PlantStatePubSubType>(s, 1, [](auto& m) { m.torque_limited(true); }),
               offset_of<PlantStatePubSubType>(s, 1, [](auto& m) { m.safe_stop(true); })};
    topics.push_back(topic_of<PlantState, PlantStatePubSubType>(dds::kPlantStateTopic, "trep::PlantState",
                                                                 dds::kStreamWriterProfile, s, l));
  }
  {
    const JointCommand c = valid_command(1);
    PayloadLayout l;
    l.enums = {offset_of<JointCommandPubSubType>(c, 4, [](auto& m) { m.mode(COMMAND_VELOCITY); })};
    topics.push_back(topic_of<JointCommand, JointCommandPubSubType>(dds::kCommandTopic, "trep::JointCommand",
                                                                     dds::kStreamWriterProfile, c, l));
  }
  {
    ControllerDiagnostics d;
    d.seq(1);
    d.law("pivs");
    PayloadLayout l;
    l.lengths = {offset_of<ControllerDiagnosticsPubSubType>(d, 4, [](auto& m) { m.law("pivs_sr"); })};
    l.bools = {offset_of<ControllerDiagnosticsPubSubType>(d, 1, [](auto& m) { m.nonfinite_guard(true); })};
    topics.push_back(topic_of<ControllerDiagnostics, ControllerDiagnosticsPubSubType>(
        dds::kDiagnosticsTopic, "trep::ControllerDiagnostics", dds::kStreamWriterProfile, d, l));
  }
  {
    const TrajectoryPlan p = valid_plan(0);
    PayloadLayout l;
    l.lengths = {offset_of<TrajectoryPlanPubSubType>(p, 4, [](auto& m) { m.name("fuzz plan"); }),
                 offset_of<TrajectoryPlanPubSubType>(p, 4, [](auto& m) { m.segments().pop_back(); })};
    l.enums = {offset_of<TrajectoryPlanPubSubType>(p, 4, [](auto& m) { m.segments()[0].kind(SEGMENT_ARC); }),
               offset_of<TrajectoryPlanPubSubType>(p, 4, [](auto& m) { m.segments()[1].kind(SEGMENT_ARC); })};
    topics.push_back(topic_of<TrajectoryPlan, TrajectoryPlanPubSubType>(dds::kTrajectoryTopic, "trep::TrajectoryPlan",
                                                                         dds::kLatchedWriterProfile, p, l));
  }
  {
    BaseEstimate e;
    e.seq(99);
    e.stiffness_n_m(100);
    PayloadLayout l;
    l.bools = {offset_of<BaseEstimatePubSubType>(e, 1, [](auto& m) { m.valid(true); })};
    topics.push_back(topic_of<BaseEstimate, BaseEstimatePubSubType>(dds::kBaseEstimateTopic, "trep::BaseEstimate",
                                                                     dds::kStreamWriterProfile, e, l));
  }
  {
    BridgeStatus b;
    b.reason("running");
    b.rejected_by_class("bad_crc=0");
    PayloadLayout l;
    l.enums = {offset_of<BridgeStatusPubSubType>(b, 4, [](auto& m) { m.state(BRIDGE_RUNNING); })};
    l.lengths = {offset_of<BridgeStatusPubSubType>(b, 4, [](auto& m) { m.reason("ready"); }),
                 offset_of<BridgeStatusPubSubType>(b, 4, [](auto& m) { m.rejected_by_class("bad_crc=12"); })};
    l.bools = {offset_of<BridgeStatusPubSubType>(b, 1, [](auto& m) { m.estop_latched(true); })};
    topics.push_back(topic_of<BridgeStatus, BridgeStatusPubSubType>(dds::kBridgeStatusTopic, "trep::BridgeStatus",
                                                                     dds::kLatchedWriterProfile, b, l));
  }
  {
    EStop s;
    s.source("fuzz");
    PayloadLayout l;
    l.bools = {offset_of<EStopPubSubType>(s, 1, [](auto& m) { m.stop(true); })};
    l.lengths = {offset_of<EStopPubSubType>(s, 4, [](auto& m) { m.source("fuzz test"); })};
    topics.push_back(
        topic_of<EStop, EStopPubSubType>(dds::kBridgeEstopTopic, "trep::EStop", dds::kLatchedWriterProfile, s, l));
  }
  return topics;
}

bool RawWriterType::serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) {
  const auto* sample = static_cast<inspect::RawSample*>(data);
  if (sample->bytes.size() > payload->max_size) return false;
  std::copy(sample->bytes.begin(), sample->bytes.end(), payload->data);
  payload->length = static_cast<std::uint32_t>(sample->bytes.size());
  payload->encapsulation = CDR_LE;
  return true;
}

}  // namespace trep::test_support
