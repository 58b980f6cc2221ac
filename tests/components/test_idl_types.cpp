// DynamicTypes built from IDL text at run time (Cyclone DDS's IDL parser) decode what the compiled
// types (fastddsgen) serialize, bit for bit; a sample of another version of a type converts by
// member name; IDL that cannot become a DynamicType is a one-line error naming the construct.
#include <gtest/gtest.h>
#include <trepPubSubTypes.h>

#include <fastrtps/types/DynamicData.h>
#include <fastrtps/types/DynamicDataFactory.h>
#include <fastrtps/types/DynamicPubSubType.h>
#include <fastrtps/types/DynamicType.h>
#include <fastrtps/types/DynamicTypeMember.h>
#include <fastrtps/types/MemberDescriptor.h>
#include <fastrtps/types/TypeDescriptor.h>

#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "../support/later_idl.hpp"
#include "trep/idl/idl_text.hpp"
#include "trep/inspect/decode.hpp"
#include "trep/inspect/idl_types.hpp"
#include "trep/inspect/payload.hpp"
#include "trep/inspect/sample_converter.hpp"

namespace {

namespace xt = eprosima::fastrtps::types;
using Bytes = std::vector<std::uint8_t>;
using trep::inspect::type_from_idl;

// Every structure of idl/trep.idl with its generated type support.
struct CompiledType {
  std::string name;
  std::function<std::unique_ptr<eprosima::fastdds::dds::TopicDataType>()> make;
};

template <class PubSub>
CompiledType compiled(const char* name) {
  return {name, [] { return std::make_unique<PubSub>(); }};
}

const std::vector<CompiledType>& trep_structures() {
  static const std::vector<CompiledType> types = {
      compiled<trep::PlantStatePubSubType>("trep::PlantState"),
      compiled<trep::JointCommandPubSubType>("trep::JointCommand"),
      compiled<trep::ControllerDiagnosticsPubSubType>("trep::ControllerDiagnostics"),
      compiled<trep::BaseEstimatePubSubType>("trep::BaseEstimate"),
      compiled<trep::BridgeStatusPubSubType>("trep::BridgeStatus"),
      compiled<trep::EStopPubSubType>("trep::EStop"),
      compiled<trep::ProcessStatusPubSubType>("trep::ProcessStatus"),
      compiled<trep::TrajectorySegmentPubSubType>("trep::TrajectorySegment"),
      compiled<trep::TrajectoryPlanPubSubType>("trep::TrajectoryPlan"),
  };
  return types;
}

std::vector<std::pair<xt::MemberId, xt::DynamicTypeMember*>> members_of(const xt::DynamicType_ptr& type) {
  std::map<xt::MemberId, xt::DynamicTypeMember*> by_id;
  type->get_all_members(by_id);
  return {by_id.begin(), by_id.end()};
}

// Distinct values in every field (value k of the sample): doubles that need all 17 digits, a
// subnormal, integers past 2^53, the last enum literal, true, strings with CSV's special characters.
void fill(xt::DynamicData* data, xt::MemberId id, const xt::DynamicType_ptr& type, int& k);

void fill_struct(xt::DynamicData* data, const xt::DynamicType_ptr& type, int& k) {
  for (const auto& [id, member] : members_of(type)) fill(data, id, member->get_descriptor()->get_type(), k);
}

void fill(xt::DynamicData* data, xt::MemberId id, const xt::DynamicType_ptr& type, int& k) {
  ++k;
  switch (type->get_kind()) {
    case xt::TK_STRUCTURE: {
      xt::DynamicData* nested = data->loan_value(id);
      fill_struct(nested, type, k);
      data->return_loaned_value(nested);
      return;
    }
    case xt::TK_ARRAY:
    case xt::TK_SEQUENCE: {
      xt::DynamicData* items = data->loan_value(id);
      const std::uint32_t n = type->get_kind() == xt::TK_ARRAY ? type->get_descriptor()->get_total_bounds() : 3;
      for (std::uint32_t i = 0; i < n; ++i) {
        xt::MemberId item = i;
        if (type->get_kind() == xt::TK_SEQUENCE) {
          ASSERT_EQ(items->insert_sequence_data(item), xt::ReturnCode_t::RETCODE_OK);
        }
        fill(items, item, type->get_descriptor()->get_element_type(), k);
      }
      data->return_loaned_value(items);
      return;
    }
    case xt::TK_FLOAT64:
      EXPECT_EQ(data->set_float64_value(k % 5 == 0 ? 4.9e-324 * k : 0.1 * k + 1.0 / 3.0, id), xt::ReturnCode_t::RETCODE_OK);
      return;
    case xt::TK_UINT64: data->set_uint64_value((std::uint64_t{1} << 60) + k, id); return;
    case xt::TK_INT64: data->set_int64_value(-(std::int64_t{1} << 58) - k, id); return;
    case xt::TK_INT32: data->set_int32_value(-100000 - k, id); return;
    case xt::TK_BOOLEAN: data->set_bool_value(true, id); return;
    case xt::TK_STRING8: data->set_string_value("text " + std::to_string(k) + ", \"quoted\"", id); return;
    case xt::TK_ENUM: {
      const auto literals = members_of(type);
      ASSERT_EQ(data->set_enum_value(literals.back().second->get_name(), id), xt::ReturnCode_t::RETCODE_OK);
      return;
    }
    default: FAIL() << "the test fills no member of kind " << static_cast<int>(type->get_kind());
  }
}

// A sample with every field set, serialized by the generated (fastddsgen) type support.
Bytes generated_sample(const CompiledType& t) {
  const xt::DynamicType_ptr type = trep::inspect::compiled_type(t.name);
  EXPECT_TRUE(type) << t.name;
  if (!type) return {};
  xt::DynamicData_ptr data(xt::DynamicDataFactory::get_instance()->create_data(type));
  int k = 0;
  fill_struct(data.get(), type, k);
  xt::DynamicPubSubType dynamic_support(type);
  eprosima::fastrtps::rtps::SerializedPayload_t filled(dynamic_support.getSerializedSizeProvider(data.get())() + 4);
  EXPECT_TRUE(dynamic_support.serialize(data.get(), &filled));
  const auto support = t.make();
  void* sample = support->createData();
  EXPECT_TRUE(trep::inspect::deserialize_payload(*support, filled.data, filled.length, sample)) << t.name;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(support->getSerializedSizeProvider(sample)());
  EXPECT_TRUE(support->serialize(sample, &payload));
  support->deleteData(sample);
  return {payload.data, payload.data + payload.length};
}

std::map<std::string, std::string> fields_of(const trep::inspect::DynamicDecoder& decoder, const Bytes& bytes) {
  std::vector<trep::inspect::Field> fields;
  decoder.decode(bytes.data(), bytes.size(), fields);
  std::map<std::string, std::string> by_name;
  for (const auto& f : fields) by_name[f.name] = f.text;
  return by_name;
}

Bytes reserialized(const xt::DynamicType_ptr& type, const Bytes& bytes) {
  xt::DynamicPubSubType support(type);
  xt::DynamicData_ptr data(xt::DynamicDataFactory::get_instance()->create_data(type));
  EXPECT_TRUE(trep::inspect::deserialize_payload(support, bytes.data(), bytes.size(), data.get()));
  eprosima::fastrtps::rtps::SerializedPayload_t payload(support.getSerializedSizeProvider(data.get())() + 4);
  EXPECT_TRUE(support.serialize(data.get(), &payload));
  return {payload.data, payload.data + payload.length};
}

std::string idl_error(const std::string& idl, const std::string& type_name) {
  try {
    type_from_idl(idl, type_name);
  } catch (const trep::inspect::IdlError& e) {
    return e.what();
  }
  return "";
}

// A sample of the later IDL's PlantState (tests/support/later_idl.hpp), every member set.
const char* const kPlantStateSample = R"({stamp_s: 0.30000000000000004, seq: 9007199254740993, base_offset_m: -7.5,
  q: [0.1, -0.2, 1e-300], dq: [1, 2, 3], base_x_m: 0.0018123456789012345, base_dx_m_s: -0.25, base_ddx_m_s2: 12.5,
  ddq: [4, 5, 6], tau_applied: [1.5, -0.5, 0.125], torque_limited: true, late_commands: 7, source: PLANT_HARDWARE,
  safe_stop: true, note: "recorded by v2"})";

}  // namespace

TEST(IdlTypes, EveryStructureOfTrepIdlDecodesTheGeneratedSamplesBitForBit) {
  for (const CompiledType& t : trep_structures()) {
    SCOPED_TRACE(t.name);
    const xt::DynamicType_ptr from_idl = type_from_idl(trep::idl::idl_text(), t.name);
    ASSERT_TRUE(from_idl);
    EXPECT_EQ(from_idl->get_name(), t.name);
    const Bytes bytes = generated_sample(t);
    ASSERT_GT(bytes.size(), 4u);
    const auto expected = fields_of(trep::inspect::DynamicDecoder(t.name), bytes);
    const auto decoded = fields_of(trep::inspect::DynamicDecoder(from_idl), bytes);
    EXPECT_EQ(decoded, expected);
    EXPECT_GE(decoded.size(), members_of(from_idl).size());
    EXPECT_EQ(reserialized(from_idl, bytes), bytes) << "the IDL's type encodes the sample as the generated code did";
    const trep::inspect::SampleConverter converter(from_idl, trep::inspect::compiled_type(t.name), {});
    EXPECT_TRUE(converter.same_layout());
    EXPECT_TRUE(converter.unfilled().empty());
  }
}

TEST(IdlTypes, FieldsDecodeToTheValuesTheGeneratedTypeHeld) {
  trep::PlantState state;
  state.seq(9007199254740993ull);
  state.stamp_s(0.1 + 0.2);
  state.q({0.1, -0.2, 4.9e-324});
  state.base_x_m(std::nextafter(1.0, 2.0));
  state.dq({-0.0, std::numeric_limits<double>::infinity(), std::nan("")});
  state.base_dx_m_s(-0.0);
  state.source(trep::PLANT_HARDWARE);
  state.safe_stop(true);
  trep::PlantStatePubSubType support;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(support.getSerializedSizeProvider(&state)());
  ASSERT_TRUE(support.serialize(&state, &payload));
  const auto fields = fields_of(trep::inspect::DynamicDecoder(type_from_idl(trep::idl::idl_text(), "trep::PlantState")),
                                Bytes(payload.data, payload.data + payload.length));
  EXPECT_EQ(fields.at("seq"), "9007199254740993");
  EXPECT_EQ(fields.at("stamp_s"), "0.30000000000000004");
  EXPECT_EQ(fields.at("q[2]"), "4.9406564584124654e-324");
  EXPECT_EQ(fields.at("base_x_m"), "1.0000000000000002");
  EXPECT_EQ(fields.at("dq[0]"), "-0");
  EXPECT_EQ(fields.at("base_dx_m_s"), "-0");
  EXPECT_EQ(fields.at("dq[1]"), "inf");
  EXPECT_EQ(fields.at("dq[2]"), "nan");
  EXPECT_EQ(fields.at("source"), "PLANT_HARDWARE");
  EXPECT_EQ(fields.at("safe_stop"), "1");
}

TEST(IdlTypes, LongStringsAndSequencesPassFastDdsDefaultBounds) {
  trep::TrajectoryPlan plan;
  plan.name(std::string(1000, 'n'));
  plan.segments().resize(250);
  for (std::size_t i = 0; i < plan.segments().size(); ++i) plan.segments()[i].duration_s(static_cast<double>(i));
  trep::TrajectoryPlanPubSubType support;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(support.getSerializedSizeProvider(&plan)());
  ASSERT_TRUE(support.serialize(&plan, &payload));
  const auto fields = fields_of(trep::inspect::DynamicDecoder(type_from_idl(trep::idl::idl_text(), "trep::TrajectoryPlan")),
                                Bytes(payload.data, payload.data + payload.length));
  EXPECT_EQ(fields.at("name"), plan.name());
  EXPECT_EQ(fields.at("segments[249].duration_s"), "249");
}

TEST(IdlTypes, TypedefsNestedModulesAndMultiDimensionalArrays) {
  const auto type = type_from_idl(R"(
    module outer { module inner {
      typedef double Vec3[3];
      typedef sequence<Vec3, 4> Path;
      struct Point { Vec3 p; long id; };
      struct Shape { Path path; Point corners[4]; double grid[2][3]; string<16> label; short s; unsigned short us; float f;
                     char c; octet o; };
    }; };)",
                                  "outer::inner::Shape");
  ASSERT_TRUE(type);
  EXPECT_EQ(type->get_name(), "outer::inner::Shape");
  const auto bytes = trep::inspect::encode_yaml(
      type, "{path: [[1, 2, 3]], corners: [{p: [1, 1, 1], id: 4}, {id: 5}, {id: 6}, {id: 7}], label: hi, s: -3, c: x, o: 255}");
  const auto fields = fields_of(trep::inspect::DynamicDecoder(type), bytes);
  EXPECT_EQ(fields.at("path[0][2]"), "3");
  EXPECT_EQ(fields.at("corners[0].id"), "4");
  EXPECT_EQ(fields.at("corners[3].id"), "7");
  EXPECT_EQ(fields.at("grid[5]"), "0") << "2 x 3 values, flat";
  EXPECT_EQ(fields.count("grid[6]"), 0u);
  EXPECT_EQ(fields.at("label"), "hi");
  EXPECT_EQ(fields.at("o"), "255");
}

TEST(IdlTypes, BadIdlIsAOneLineErrorNamingTheProblem) {
  const std::string bad_syntax = idl_error("module trep { struct A { double x; } };", "trep::A");
  EXPECT_EQ(bad_syntax.rfind("IDL line 1:", 0), 0u) << bad_syntax;
  EXPECT_NE(bad_syntax.find("syntax error"), std::string::npos) << bad_syntax;
  EXPECT_NE(idl_error("module trep { struct A { Foo x; }; };", "trep::A").find("'Foo' cannot be resolved"), std::string::npos);
  EXPECT_EQ(idl_error("", "trep::A"), "IDL: no type trep::A");
  EXPECT_EQ(idl_error(trep::idl::idl_text(), "trep::Nope"), "IDL: no type trep::Nope");
  EXPECT_EQ(idl_error(trep::idl::idl_text(), "PlantState"), "IDL: no type PlantState") << "names are scoped";
  EXPECT_EQ(idl_error(trep::idl::idl_text(), "trep::PlantSource"), "IDL: trep::PlantSource is a enum, not a structure");
  EXPECT_EQ(idl_error("module m { union U switch (long) { case 1: double a; }; struct S { U u; }; };", "m::S"),
            "m::S.u: union m::U is not supported");
  EXPECT_EQ(idl_error("module m { struct S { long double x; }; };", "m::S"), "m::S.x: long double is not supported");
  EXPECT_EQ(idl_error("module m { struct S { wchar w; }; };", "m::S"), "m::S.w: wchar is not supported");
  EXPECT_EQ(idl_error("module m { struct S { int8 i; }; };", "m::S"), "m::S.i: int8 is not supported");
  // uint8 is one unsigned byte, as octet (Foxglove's schemas: sequence<uint8> data).
  EXPECT_EQ(type_from_idl("module m { struct S { uint8 b; sequence<uint8> d; }; };", "m::S")->get_members_count(), 2u);
  EXPECT_EQ(idl_error("module m { struct S { @optional double x; }; };", "m::S"),
            "m::S.x: @optional and @external members are not supported");
  EXPECT_EQ(idl_error("module m { @mutable struct S { double x; }; };", "m::S"),
            "m::S: only final structures are supported (appendable and mutable ones encode differently)");
  EXPECT_EQ(idl_error("module m { struct B { double x; }; struct S : B { double y; }; };", "m::S"),
            "m::S: struct inheritance is not supported");
  EXPECT_EQ(idl_error("#include \"other.idl\"\nmodule m { struct S { double x; }; };", "m::S").rfind("IDL line", 0), 0u);
  // What the unsupported types are next to does not matter.
  EXPECT_TRUE(type_from_idl("module m { union U switch (long) { case 1: double a; }; struct S { double x; }; };", "m::S"));
}

TEST(SampleConverter, ASampleOfAnotherVersionOfTheTypeConvertsByMemberName) {
  const auto v2 = type_from_idl(trep::test_support::kLaterPlantStateIdl, "trep::PlantState");
  const Bytes recorded = trep::inspect::encode_yaml(v2, kPlantStateSample);

  // Read as this build's type directly, the bytes are wrong or refused.
  trep::PlantState misread;
  if (trep::inspect::decode_typed<trep::PlantStatePubSubType>(recorded, misread)) {
    EXPECT_NE(misread.stamp_s(), 0.30000000000000004);
  }

  const trep::inspect::SampleConverter converter(v2, trep::inspect::compiled_type("trep::PlantState"),
                                                 {"seq", "stamp_s", "q", "base_x_m", "source"});
  EXPECT_FALSE(converter.same_layout());
  EXPECT_TRUE(converter.unfilled().empty());
  trep::PlantState state;
  ASSERT_TRUE(trep::inspect::decode_typed<trep::PlantStatePubSubType>(converter.convert(recorded.data(), recorded.size()), state));
  EXPECT_EQ(state.seq(), 9007199254740993ull);
  EXPECT_EQ(state.stamp_s(), 0.30000000000000004);
  EXPECT_EQ(state.q()[2], 1e-300);
  EXPECT_EQ(state.base_x_m(), 0.0018123456789012345);
  EXPECT_EQ(state.base_ddx_m_s2(), 12.5);
  EXPECT_EQ(state.tau_applied()[2], 0.125);
  EXPECT_EQ(state.late_commands(), 7u);
  EXPECT_EQ(state.source(), trep::PLANT_HARDWARE);
  EXPECT_TRUE(state.torque_limited());
  EXPECT_TRUE(state.safe_stop());
}

TEST(SampleConverter, ANeededMemberTheRecordedTypeLacksIsNamed) {
  const auto old = type_from_idl("module trep { struct PlantState { unsigned long long seq; float stamp_s; double q[2]; }; };",
                                 "trep::PlantState");
  const auto compiled = trep::inspect::compiled_type("trep::PlantState");
  auto error = [&](const std::vector<std::string>& needed) {
    try {
      trep::inspect::SampleConverter(old, compiled, needed);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error({"seq", "base_x_m"}), "trep::PlantState.base_x_m: not in the recorded type");
  EXPECT_EQ(error({"stamp_s"}), "trep::PlantState.stamp_s: float recorded, double here");
  EXPECT_EQ(error({"q"}), "trep::PlantState.q: double[2] recorded, double[3] here");
  EXPECT_EQ(error({"nope"}), "trep::PlantState.nope: no such member in this build's type");
  EXPECT_EQ(error({"seq"}), "");

  const trep::inspect::SampleConverter converter(old, compiled, {"seq"});
  EXPECT_EQ(converter.unfilled().size(), 12u);  // every member but seq
  const Bytes recorded = trep::inspect::encode_yaml(old, "{seq: 42, stamp_s: 0.5, q: [1, 2]}");
  trep::PlantState state;
  ASSERT_TRUE(trep::inspect::decode_typed<trep::PlantStatePubSubType>(converter.convert(recorded.data(), recorded.size()), state));
  EXPECT_EQ(state.seq(), 42u);
  EXPECT_EQ(state.stamp_s(), 0.0) << "a member of another type is left at zero, not converted";
}

TEST(SampleConverter, NestedStructuresInSequencesAndEnumsByLiteral) {
  // The segment's members reordered, the enum's literals too: each value keeps its meaning.
  const auto recorded_type = type_from_idl(R"(
    module trep {
      enum SegmentKind { SEGMENT_ARC, SEGMENT_LINE, SEGMENT_HOLD, SEGMENT_SPIRAL };
      struct TrajectorySegment { double sweep_rad; SegmentKind kind; double t_start_s; double duration_s; double start[2];
        double end[2]; double centre[2]; double radius_m; double phi_start_rad; };
      struct TrajectoryPlan { string name; sequence<TrajectorySegment> segments; double t_origin_s; unsigned long long plan_id; };
    };)",
                                           "trep::TrajectoryPlan");
  const trep::inspect::SampleConverter converter(recorded_type, trep::inspect::compiled_type("trep::TrajectoryPlan"),
                                                 {"name", "segments", "t_origin_s"});
  const Bytes recorded = trep::inspect::encode_yaml(recorded_type, R"({name: p, t_origin_s: 2.5, plan_id: 3,
      segments: [{kind: SEGMENT_LINE, duration_s: 1, end: [0.5, 0.25]}, {kind: SEGMENT_HOLD, sweep_rad: 3.25}]})");
  trep::TrajectoryPlan plan;
  ASSERT_TRUE(trep::inspect::decode_typed<trep::TrajectoryPlanPubSubType>(converter.convert(recorded.data(), recorded.size()), plan));
  EXPECT_EQ(plan.name(), "p");
  EXPECT_EQ(plan.t_origin_s(), 2.5);
  EXPECT_EQ(plan.plan_id(), 3u);
  ASSERT_EQ(plan.segments().size(), 2u);
  EXPECT_EQ(plan.segments()[0].kind(), trep::SEGMENT_LINE);
  EXPECT_EQ(plan.segments()[0].end()[1], 0.25);
  EXPECT_EQ(plan.segments()[1].kind(), trep::SEGMENT_HOLD);
  EXPECT_EQ(plan.segments()[1].sweep_rad(), 3.25);

  const Bytes spiral = trep::inspect::encode_yaml(recorded_type, "{segments: [{kind: SEGMENT_SPIRAL}]}");
  try {
    converter.convert(spiral.data(), spiral.size());
    FAIL() << "a literal this build lacks converted";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "segments[0].kind: this build's enum has no literal SEGMENT_SPIRAL");
  }
}
