// A seeded fuzz of every topic's CDR payload with no network: the readers' type support
// (dds::CheckedType) never throws and counts every payload that does not decode; trep-log's
// decoders (the generated types in load_run, the XTypes decoder of export) fail with one message.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <iostream>
#include <map>
#include <typeinfo>

#include "../support/cdr_fuzz.hpp"
#include "trep/components/dds.hpp"
#include "trep/components/temp_dir.hpp"
#include "trep/idl/idl_text.hpp"
#include "trep/inspect/decode.hpp"
#include "trep/inspect/idl_types.hpp"
#include "trep/experiment/run_log.hpp"
#include "trep/logger/export.hpp"
#include "trep/logger/mcap.hpp"

using namespace trep::test_support;

namespace {

constexpr std::uint32_t kSeed = 20261215;
constexpr int kMutationsPerTopic = 4000;
// A length prefix decoded into an allocation of gigabytes would show in the peak resident size.
constexpr long kMaxPeakRss_kb = 512 * 1024;

template <class PubSubType, class Msg>
bool checked_decode(trep::dds::DecodeFailures& failures, const Bytes& bytes, Msg& out) {
  trep::dds::CheckedType<PubSubType> type(failures);
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(bytes.size()));
  std::copy(bytes.begin(), bytes.end(), payload.data);
  payload.length = static_cast<std::uint32_t>(bytes.size());
  return type.deserialize(&payload, &out);
}

template <class PubSubType, class Msg>
void fuzz_checked_type(const FuzzTopic& topic, PayloadFuzzer& fuzzer) {
  trep::dds::DecodeFailures& failures = trep::dds::DecodeFailures::of("unit/" + topic.topic);
  std::map<Mutation, int> failed_by_kind;
  std::uint64_t expected_failures = 0;
  for (int i = 0; i < kMutationsPerTopic; ++i) {
    Mutation kind;
    const Bytes bytes = fuzzer.mutate(topic.valid, topic.layout, kind);
    Msg out;
    bool ok = false;
    EXPECT_NO_THROW(ok = checked_decode<PubSubType>(failures, bytes, out)) << to_string(kind);
    EXPECT_EQ(trep::dds::CheckedType<PubSubType>::failed_on_this_thread(), !ok);
    if (!ok) {
      ++expected_failures;
      ++failed_by_kind[kind];
    }
  }
  EXPECT_EQ(failures.count(), expected_failures) << topic.topic;
  EXPECT_GT(expected_failures, 0u) << topic.topic;
  std::cout << topic.topic << ": " << expected_failures << " of " << kMutationsPerTopic << " did not decode (";
  for (const auto& [kind, n] : failed_by_kind) std::cout << to_string(kind) << " " << n << ", ";
  std::cout << ")\n";
}

long peak_rss_kb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

}  // namespace

// What the readers' type support guards against: the generated code lets a Fast CDR exception out.
TEST(PayloadFuzz, GeneratedCodeThrowsOnABoolByteOf2) {
  const FuzzTopic state = fuzz_topics().front();
  Bytes bad = state.valid;
  bad[state.layout.bools.front()] = 2;
  trep::PlantStatePubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(bad.size()));
  std::copy(bad.begin(), bad.end(), payload.data);
  payload.length = static_cast<std::uint32_t>(bad.size());
  trep::PlantState out;
  EXPECT_ANY_THROW(type.deserialize(&payload, &out));
  trep::dds::DecodeFailures& failures = trep::dds::DecodeFailures::of("unit/bool");
  EXPECT_FALSE(checked_decode<trep::PlantStatePubSubType>(failures, bad, out));
  EXPECT_EQ(failures.count(), 1u);
  EXPECT_NE(trep::dds::undecodable_note().find("1 samples of unit/bool did not decode"), std::string::npos);
}

TEST(PayloadFuzz, CheckedTypesNeverThrowAndCountEveryFailure) {
  std::cout << "seed " << kSeed << "\n";
  PayloadFuzzer fuzzer(kSeed);
  const std::vector<FuzzTopic> topics = fuzz_topics();
  fuzz_checked_type<trep::PlantStatePubSubType, trep::PlantState>(topics[0], fuzzer);
  fuzz_checked_type<trep::JointCommandPubSubType, trep::JointCommand>(topics[1], fuzzer);
  fuzz_checked_type<trep::ControllerDiagnosticsPubSubType, trep::ControllerDiagnostics>(topics[2], fuzzer);
  fuzz_checked_type<trep::TrajectoryPlanPubSubType, trep::TrajectoryPlan>(topics[3], fuzzer);
  fuzz_checked_type<trep::BaseEstimatePubSubType, trep::BaseEstimate>(topics[4], fuzzer);
  fuzz_checked_type<trep::BridgeStatusPubSubType, trep::BridgeStatus>(topics[5], fuzzer);
  fuzz_checked_type<trep::EStopPubSubType, trep::EStop>(topics[6], fuzzer);
  EXPECT_LT(peak_rss_kb(), kMaxPeakRss_kb);
}

// The XTypes decoder, of the compiled types (trep-topic) and of the log's IDL (export): every
// payload either decodes or fails with std::runtime_error.
TEST(PayloadFuzz, DynamicDecoderFailsCleanly) {
  PayloadFuzzer fuzzer(kSeed + 1);
  for (const FuzzTopic& topic : fuzz_topics()) {
    const trep::inspect::DynamicDecoder compiled(topic.type_name);
    const trep::inspect::DynamicDecoder from_idl(trep::inspect::type_from_idl(trep::idl::idl_text(), topic.type_name));
    for (const trep::inspect::DynamicDecoder* decoder : {&compiled, &from_idl}) {
      std::vector<trep::inspect::Field> fields;
      int failed = 0;
      for (int i = 0; i < kMutationsPerTopic / 4; ++i) {
        Mutation kind;
        const Bytes bytes = fuzzer.mutate(topic.valid, topic.layout, kind);
        try {
          decoder->decode(bytes.data(), bytes.size(), fields);
        } catch (const std::runtime_error&) {
          ++failed;
        } catch (const std::exception& e) {
          ADD_FAILURE() << topic.topic << ": " << to_string(kind) << " threw something else than std::runtime_error: "
                        << typeid(e).name() << " " << e.what();
        }
      }
      EXPECT_GT(failed, 0) << topic.topic;
    }
  }
  EXPECT_LT(peak_rss_kb(), kMaxPeakRss_kb);
}

// load_run over a log holding garbage: one message that counts what does not decode.
TEST(PayloadFuzz, LoadRunCountsWhatDoesNotDecode) {
  trep::TempDir dir;
  const std::string path = dir.file("garbage.mcap");
  PayloadFuzzer fuzzer(kSeed + 2);
  const std::vector<FuzzTopic> topics = fuzz_topics();
  std::size_t undecodable = 0;
  {
    trep::mcap::Writer writer(path, {});
    std::uint32_t sequence = 0;
    for (const FuzzTopic& topic : topics) {
      const std::uint16_t schema = writer.add_schema(topic.type_name, "omgidl", trep::idl::idl_text());
      const std::uint16_t channel = writer.add_channel(schema, topic.topic, "cdr", {{"dds_type", topic.type_name}});
      // The plan once, valid: a second one is its own error.
      if (topic.topic == trep::dds::kTrajectoryTopic) {
        ++sequence;
        writer.write(channel, sequence, sequence, sequence, topic.valid.data(), topic.valid.size());
        continue;
      }
      for (int i = 0; i < 200; ++i) {
        Mutation kind;
        const Bytes bytes = fuzzer.mutate(topic.valid, topic.layout, kind);
        // load_run decodes the topics of its metrics only.
        const bool read = topic.topic == trep::dds::kPlantStateTopic || topic.topic == trep::dds::kDiagnosticsTopic ||
                          topic.topic == trep::dds::kBaseEstimateTopic;
        if (read && !topic.decodes(bytes)) ++undecodable;
        ++sequence;
        writer.write(channel, sequence, sequence, sequence, bytes.data(), bytes.size());
      }
    }
    writer.close();
  }
  ASSERT_GT(undecodable, 0u);
  try {
    trep::experiment::load_run(path);
    FAIL() << "a log with garbage loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), path + ": " + std::to_string(undecodable) + " messages do not decode");
  }
}

// A recorded plan that decodes but is unusable (NaN, an unknown segment kind, no segments) names the file.
TEST(PayloadFuzz, LoadRunRefusesAnUnusablePlan) {
  trep::TempDir dir;
  trep::TrajectoryPlan plans[3] = {valid_plan(0), valid_plan(0), valid_plan(0)};
  plans[0].segments()[1].radius_m(std::nan(""));
  plans[1].segments()[0].kind(static_cast<trep::SegmentKind>(7));
  plans[2].segments().clear();
  for (const trep::TrajectoryPlan& plan : plans) {
    const std::string path = dir.file("plan.mcap");
    {
      trep::mcap::Writer writer(path, {});
      const std::uint16_t channel =
          writer.add_channel(writer.add_schema("trep::TrajectoryPlan", "omgidl", trep::idl::idl_text()), trep::dds::kTrajectoryTopic, "cdr", {});
      const Bytes bytes = serialize<trep::TrajectoryPlanPubSubType>(plan);
      writer.write(channel, 0, 1, 1, bytes.data(), bytes.size());
      writer.close();
    }
    try {
      trep::experiment::load_run(path);
      FAIL() << "an unusable plan loaded";
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()).rfind(path + ": the recorded plan is unusable: trajectory plan 'fuzz'", 0), 0u)
          << e.what();
    }
  }
}
