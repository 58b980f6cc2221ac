// A seeded fuzz of every topic's CDR payload into the real processes (issue 10): a raw writer in
// this process publishes valid samples serialized by the generated types, then mutated (truncated,
// bit flips, huge length prefixes, NaN/inf doubles, enums and bools out of range, trailing bytes)
// and random bytes. No process crashes or hangs, each counts what did not decode and what it
// rejected, no command answers a non-finite state, and the plant never applies a non-finite command.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <mutex>
#include <regex>
#include <set>
#include <thread>

#include "../support/cdr_fuzz.hpp"
#include "../support/programs.hpp"
#include "trep/components/convert.hpp"
#include "trep/components/dds.hpp"
#include "trep/model/model.hpp"
#include "trep/trajectory/plan_message.hpp"

using namespace trep::test_support;
using namespace std::chrono_literals;
using trep::ChildProcess;

namespace {

constexpr std::uint32_t kSeed = 1215;
constexpr int kDomainControllerSide = 120;
constexpr int kDomainPlant = 121;
constexpr int kDomainMalformedPlan = 122;
constexpr auto kStopLimit = 2s;          // SIGTERM to exit
constexpr std::uint64_t kMutantSeq = 1'000'000;  // mutated samples' seqs start here: apart from the valid ones

std::string qos_file() { return source("deploy/qos.xml"); }

// One raw writer per topic, in a participant of its own (a topic's type is the participant's).
class FuzzWriters {
 public:
  FuzzWriters(int domain, const std::string& name, const std::vector<FuzzTopic>& topics)
      : participant_(name, trep::dds::DdsOptions{domain, qos_file(), "default"}) {
    for (const FuzzTopic& t : topics)
      writers_[t.topic] = participant_.create_writer(
          t.topic, eprosima::fastdds::dds::TypeSupport(new RawWriterType(t.type_name)), t.writer_profile, nullptr);
  }
  void write(const std::string& topic, const Bytes& bytes) {
    trep::inspect::RawSample sample{bytes};
    writers_.at(topic)->write(&sample);
  }
  bool wait_for_readers(const std::string& topic, std::size_t at_least) {
    for (int i = 0; i < 800; ++i) {
      eprosima::fastdds::dds::PublicationMatchedStatus status;
      writers_.at(topic)->get_publication_matched_status(status);
      if (status.current_count >= static_cast<int>(at_least)) return true;
      std::this_thread::sleep_for(25ms);
    }
    return false;
  }

 private:
  trep::dds::Participant participant_;
  std::map<std::string, eprosima::fastdds::dds::DataWriter*> writers_;
};

const FuzzTopic& topic_named(const std::vector<FuzzTopic>& topics, const std::string& name) {
  for (const FuzzTopic& t : topics)
    if (t.topic == name) return t;
  throw std::logic_error("no fuzz topic " + name);
}

// The number before `suffix` in `text` (the last occurrence), or -1.
long count_before(const std::string& text, const std::string& suffix) {
  const std::regex re("(\\d+) " + suffix);
  long n = -1;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator(); ++it)
    n = std::stol((*it)[1]);
  return n;
}

std::size_t count_lines(const std::string& text, const std::string& part) {
  std::size_t n = 0;
  for (std::size_t at = text.find(part); at != std::string::npos; at = text.find(part, at + part.size())) ++n;
  return n;
}

std::string undecoded(const char* topic) { return std::string("samples of ") + topic + " did not decode"; }

// Stops `p` with SIGTERM and expects a clean exit (no signal) within kStopLimit.
void expect_prompt_clean_stop(ChildProcess& p, int expected_status = 0) {
  const auto t0 = std::chrono::steady_clock::now();
  const int status = p.stop(std::chrono::milliseconds(5000));
  const auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_EQ(status, expected_status) << p.name() << ": " << ChildProcess::describe(status);
  EXPECT_LT(took, kStopLimit) << p.name() << " took "
                              << std::chrono::duration_cast<std::chrono::milliseconds>(took).count() << " ms to stop";
}

// Polls `done` under `mutex` until it holds or `timeout` passed; its last value.
template <class Done>
bool eventually(std::mutex& mutex, Done done, std::chrono::milliseconds timeout = 10s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (done()) return true;
    }
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(25ms);
  }
}

// What the test sent of one kind of payload, by how a reader must take it.
struct Sent {
  std::size_t undecodable = 0, nonfinite = 0, finite = 0;
  void add(bool decodes, bool finite_values) {
    if (!decodes) {
      ++undecodable;
    } else {
      ++(finite_values ? finite : nonfinite);
    }
  }
};

// Whether the plant would take `plan`'s end as the run's.
bool sets_run_end(const trep::TrajectoryPlan& plan) {
  try {
    trep::convert::plan_end_stamp_s(plan);
    return true;
  } catch (const std::invalid_argument&) {
    return false;
  }
}

bool finite_command(const trep::JointCommand& c) {
  auto finite = [](const std::array<double, 3>& a) { return std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(a[2]); };
  return finite(c.tau()) && finite(c.dq_ref()) && std::isfinite(c.stamp_s()) &&
         (c.mode() == trep::COMMAND_TORQUE || c.mode() == trep::COMMAND_VELOCITY);
}

}  // namespace

// The controller's side of the graph (trajectory, controller, logger) fed by a fake plant that
// sends garbage states among valid ones, and garbage on every topic the logger records. The
// trajectory anchors its plan at the first finite state; the controller answers exactly the finite
// states; trep-log reports the garbage of the log in one line.
TEST(WireFuzz, ControllerTrajectoryAndLoggerCountAndRejectGarbage) {
  const int domain = kDomainControllerSide;
  DomainShmGuard shm{domain};
  TempDir dir;
  std::cout << "seed " << kSeed << "\n";
  PayloadFuzzer fuzzer(kSeed);
  const std::vector<FuzzTopic> topics = fuzz_topics();
  const trep::model::TrepModel model = trep::model::load_model(TREP_MODEL_FILE);
  auto state_at = [&](std::uint64_t seq) {
    trep::PlantState s = valid_state(seq);
    trep::convert::fill_plant_state(model.initial_state, s);
    return serialize<trep::PlantStatePubSubType>(s);
  };
  const ChildProcess::Env env = {{"TREP_DOMAIN", std::to_string(domain)}};
  const std::string d = std::to_string(domain), log_file = dir.file("fuzz.mcap");
  auto start = [&](const std::string& name, std::vector<std::string> argv) {
    argv.insert(argv.end(), {"--domain", d});
    return std::make_unique<ChildProcess>(name, argv, env, dir.file(name + ".out"), dir.file(name + ".err"));
  };
  auto logger = start("logger", {binary("logger/trep_logger"), "--out", log_file});
  auto trajectory = start("trajectory", {binary("trajectory/trep_trajectory")});
  auto controller = start("controller", {binary("controller/trep_controller"), "--command-readers", "2"});

  // Observer: the controller's commands and the trajectory's plan, typed.
  trep::dds::Participant observer("fuzz_observer", trep::dds::DdsOptions{domain, qos_file(), "default"});
  std::mutex mutex;
  std::multiset<std::uint64_t> answered;
  std::size_t bad_commands = 0;
  bool have_plan = false;
  trep::dds::Reader<trep::JointCommand, trep::JointCommandPubSubType> commands(
      observer, trep::dds::kCommandTopic, trep::dds::kStreamReaderProfile, [&](const trep::JointCommand& c, const auto& info) {
        if (observer.participant_name_of(info.publication_handle) != trep::dds::kControllerParticipant) return;
        std::lock_guard<std::mutex> lock(mutex);
        answered.insert(c.seq());
        bad_commands += !finite_command(c);
      });
  trep::dds::Reader<trep::TrajectoryPlan, trep::TrajectoryPlanPubSubType> plans(
      observer, trep::dds::kTrajectoryTopic, trep::dds::kLatchedReaderProfile, [&](const trep::TrajectoryPlan&, const auto& info) {
        if (observer.participant_name_of(info.publication_handle) != "trep_trajectory") return;
        std::lock_guard<std::mutex> lock(mutex);
        have_plan = true;
      });

  FuzzWriters fuzz(domain, "fuzz_plant", topics);
  ASSERT_TRUE(fuzz.wait_for_readers(trep::dds::kPlantStateTopic, 3)) << "logger, trajectory and controller";
  ASSERT_TRUE(fuzz.wait_for_readers(trep::dds::kTrajectoryTopic, 2)) << "logger and controller";
  for (const FuzzTopic& t : topics) ASSERT_TRUE(fuzz.wait_for_readers(t.topic, 1)) << t.topic;
  ASSERT_TRUE(commands.wait_for_writers(2, 20s)) << "the controller and the fuzz";

  const FuzzTopic& state = topic_named(topics, trep::dds::kPlantStateTopic);
  Sent states_before_plan, states, recorded_undecodable;
  std::set<std::uint64_t> finite_seqs;
  std::uint64_t mutant = kMutantSeq;
  // A state the test sent: counted, and the seq of a finite one kept (the controller answers it).
  auto send_state = [&](const Bytes& bytes, Sent& sent) {
    trep::PlantState s;
    const bool ok = decodes<trep::PlantStatePubSubType>(as_received(bytes), s);
    const bool finite = ok && trep::convert::all_finite(s);
    sent.add(ok, finite);
    recorded_undecodable.add(ok, true);
    if (finite) finite_seqs.insert(s.seq());
    fuzz.write(state.topic, bytes);
  };
  Mutation kind;
  // Before the plan: nothing a plan could be anchored at but the valid state that ends the phase.
  while (states_before_plan.undecodable + states_before_plan.nonfinite < 200) {
    const Bytes bytes = fuzzer.mutate(state_at(mutant++), state.layout, kind);
    trep::PlantState s;
    if (decodes<trep::PlantStatePubSubType>(as_received(bytes), s) && trep::convert::all_finite(s)) continue;
    send_state(bytes, states_before_plan);
  }
  send_state(state_at(0), states_before_plan);
  ASSERT_TRUE(eventually(mutex, [&] { return have_plan; })) << read_file(dir.file("trajectory.err"));

  constexpr std::uint64_t kPeriods = 300;
  std::size_t plans_sent = 0;
  for (std::uint64_t k = 1; k <= kPeriods; ++k) {
    send_state(state_at(k), states);
    for (int m = 0; m < 2; ++m) send_state(fuzzer.mutate(state_at(mutant++), state.layout, kind), states);
    for (const FuzzTopic& t : topics) {
      if (t.topic == state.topic) continue;
      Bytes bytes = fuzzer.mutate(t.valid, t.layout, kind);
      // Into the controller a plan must not decode: one that does but is malformed stops it (the test below).
      if (t.topic == trep::dds::kTrajectoryTopic) {
        if (t.decodes(as_received(bytes))) continue;
        ++plans_sent;
      }
      if (t.topic == trep::dds::kDiagnosticsTopic || t.topic == trep::dds::kBaseEstimateTopic)
        recorded_undecodable.add(t.decodes(as_received(bytes)), true);
      fuzz.write(t.topic, bytes);
    }
    std::this_thread::sleep_for(500us);
  }
  // An empty payload, from a writer of its own: Fast DDS's receiver refuses it (it never reaches the
  // readers' type support, and stalls that writer's reliable stream); the other writers go on.
  {
    FuzzWriters empty(domain, "fuzz_empty", {state});
    ASSERT_TRUE(empty.wait_for_readers(state.topic, 2)) << "logger and controller (the trajectory reads no more)";
    empty.write(state.topic, {});
    std::this_thread::sleep_for(100ms);
    send_state(state_at(kPeriods + 1), states);
  }
  const std::size_t expected_answers = states_before_plan.finite + states.finite;  // seqs may repeat
  eventually(mutex, [&] { return answered.size() >= expected_answers; });
  std::this_thread::sleep_for(200ms);  // anything more would be an answer too many
  {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_EQ(answered.size(), expected_answers);
    EXPECT_EQ(bad_commands, 0u);
    for (std::uint64_t seq : answered) EXPECT_EQ(finite_seqs.count(seq), 1u) << "a command answered state " << seq;
  }

  expect_prompt_clean_stop(*controller);
  expect_prompt_clean_stop(*trajectory);
  expect_prompt_clean_stop(*logger);
  const std::string controller_err = read_file(dir.file("controller.err"));
  const std::string trajectory_err = read_file(dir.file("trajectory.err"));
  std::cout << "sent before the plan: " << states_before_plan.undecodable << " undecodable, " << states_before_plan.nonfinite
            << " non-finite states; after: " << states.undecodable << " undecodable, " << states.nonfinite << " non-finite, "
            << states.finite << " finite states, " << plans_sent << " undecodable plans\n"
            << "controller: " << controller_err << "trajectory: " << trajectory_err;

  // Every state reaches the controller (reliable, kept): its counts are exact.
  EXPECT_EQ(count_before(controller_err, undecoded(trep::dds::kPlantStateTopic)),
            static_cast<long>(states_before_plan.undecodable + states.undecodable));
  EXPECT_EQ(count_before(controller_err, "non-finite states rejected"),
            static_cast<long>(states_before_plan.nonfinite + states.nonfinite));
  // Plans are latched (the newest one kept): some may be overwritten before they are taken.
  const long plans_counted = count_before(controller_err, undecoded(trep::dds::kTrajectoryTopic));
  EXPECT_GT(plans_counted, 0);
  EXPECT_LE(plans_counted, static_cast<long>(plans_sent));
  EXPECT_NE(controller_err.find("a sample did not decode: dropped (counted from here on)"), std::string::npos);
  // The trajectory read states until it published its plan (then it stops reading).
  const long trajectory_undecoded = count_before(trajectory_err, undecoded(trep::dds::kPlantStateTopic));
  EXPECT_GE(trajectory_undecoded, static_cast<long>(states_before_plan.undecodable));
  EXPECT_LE(trajectory_undecoded, static_cast<long>(states_before_plan.undecodable + states.undecodable));
  EXPECT_EQ(count_before(trajectory_err, "non-finite states rejected"), static_cast<long>(states_before_plan.nonfinite));

  // trep-log: the log's garbage in one line, never a crash.
  const ProgramResult metrics = run_program({binary("tools/trep_log/trep-log"), "metrics", log_file});
  EXPECT_EQ(metrics.status, 2) << metrics.err;
  // Plus the undecodable plans the logger took (latched: a newer one may overwrite one before).
  const long recorded = count_before(metrics.err, "messages do not decode\n");
  EXPECT_GE(recorded, static_cast<long>(recorded_undecodable.undecodable)) << metrics.err;
  EXPECT_LE(recorded, static_cast<long>(recorded_undecodable.undecodable + plans_sent)) << metrics.err;
  EXPECT_EQ(metrics.err.rfind("trep-log: error: " + log_file + ": ", 0), 0u) << metrics.err;
  EXPECT_EQ(std::count(metrics.err.begin(), metrics.err.end(), '\n'), 1) << metrics.err;
  const ProgramResult exported = run_program({binary("tools/trep_log/trep-log"), "export", log_file, "--topic", state.topic});
  EXPECT_EQ(exported.status, 2) << exported.err;
  EXPECT_NE(exported.err.find("does not decode as trep::PlantState"), std::string::npos) << exported.err;
  EXPECT_EQ(std::count(exported.err.begin(), exported.err.end(), '\n'), 1) << exported.err;
  EXPECT_EQ(run_program({binary("tools/trep_log/trep-log"), "info", log_file}).status, 0);
  EXPECT_TRUE(processes_on_domain(domain).empty());
}

// The plant (lockstep) fed by a fake controller: each state is answered by garbage commands, then
// a valid one; garbage plans come before and after the valid one. The plant steps through, every
// state it publishes is finite (it never applied a non-finite command), and its summary counts the
// commands it rejected and the samples that did not decode.
TEST(WireFuzz, PlantRejectsGarbageCommandsAndPlans) {
  const int domain = kDomainPlant;
  DomainShmGuard shm{domain};
  TempDir dir;
  // Commands are mutated on the listener's thread, plans on this one: a generator each.
  std::cout << "seeds " << kSeed + 1 << " (commands), " << kSeed + 2 << " (plans)\n";
  PayloadFuzzer command_fuzzer(kSeed + 1), fuzzer(kSeed + 2);
  const std::vector<FuzzTopic> topics = fuzz_topics();
  const FuzzTopic& command = topic_named(topics, trep::dds::kCommandTopic);
  const FuzzTopic& plan = topic_named(topics, trep::dds::kTrajectoryTopic);
  // No graph peers: the test's participants stand in for them (the fake controller is named trep_controller).
  ChildProcess plant("plant", {binary("plant_sim/trep_plant_sim"), "--domain", std::to_string(domain), "--clock", "lockstep",
                               "--command-timeout", "5", "--peers", ""},
                     {{"TREP_DOMAIN", std::to_string(domain)}}, dir.file("plant.out"), dir.file("plant.err"));
  // The plant obeys the commands of a participant named trep_controller only: this one.
  FuzzWriters fuzz(domain, trep::dds::kControllerParticipant, {command, plan});
  std::mutex mutex;
  Sent commands_sent;
  std::size_t states = 0, nonfinite_states = 0;
  std::uint64_t last_seq = 0;
  constexpr std::uint64_t kPeriods = 400;
  trep::dds::Participant observer("fuzz_observer", trep::dds::DdsOptions{domain, qos_file(), "default"});
  trep::dds::Reader<trep::PlantState, trep::PlantStatePubSubType> state_reader(
      observer, trep::dds::kPlantStateTopic, trep::dds::kStreamReaderProfile, [&](const trep::PlantState& s, const auto&) {
        std::lock_guard<std::mutex> lock(mutex);
        ++states;
        last_seq = s.seq();
        nonfinite_states += !trep::convert::all_finite(s);
        if (s.seq() >= kPeriods) return;  // enough: the test stops the plant
        Mutation kind;
        for (int m = 0; m < 3; ++m) {
          const Bytes bytes =
              command_fuzzer.mutate(serialize<trep::JointCommandPubSubType>(valid_command(s.seq())), command.layout, kind);
          trep::JointCommand c;
          const bool ok = decodes<trep::JointCommandPubSubType>(as_received(bytes), c);
          commands_sent.add(ok, ok && finite_command(c));
          fuzz.write(command.topic, bytes);
        }
        fuzz.write(command.topic, serialize<trep::JointCommandPubSubType>(valid_command(s.seq())));
      });
  ASSERT_TRUE(fuzz.wait_for_readers(command.topic, 1));
  ASSERT_TRUE(fuzz.wait_for_readers(plan.topic, 1));
  // Before the valid plan, only plans that cannot set the run's end (they do not decode, or have no finite end).
  Sent plans_before;
  Mutation kind;
  const trep::TrajectoryPlan valid = valid_plan(0);
  while (plans_before.undecodable + plans_before.nonfinite < 30) {
    const Bytes bytes = fuzzer.mutate(plan.valid, plan.layout, kind);
    trep::TrajectoryPlan p;
    const bool ok = decodes<trep::TrajectoryPlanPubSubType>(as_received(bytes), p);
    if (ok && sets_run_end(p)) continue;
    plans_before.add(ok, false);
    fuzz.write(plan.topic, bytes);
    std::this_thread::sleep_for(2ms);  // latched: each is taken before the next
  }
  trep::TrajectoryPlan long_plan = valid;
  long_plan.segments()[1].duration_s(30);  // longer than the test: it stops the plant
  fuzz.write(plan.topic, serialize<trep::TrajectoryPlanPubSubType>(long_plan));
  eventually(mutex, [&] { return last_seq >= kPeriods; });
  for (int i = 0; i < 5; ++i) fuzz.write(plan.topic, fuzzer.mutate(plan.valid, plan.layout, kind));
  std::this_thread::sleep_for(100ms);
  expect_prompt_clean_stop(plant);
  const std::string err = read_file(dir.file("plant.err"));
  std::lock_guard<std::mutex> lock(mutex);
  std::cout << "commands sent: " << commands_sent.undecodable << " undecodable, " << commands_sent.nonfinite
            << " non-finite or of an unknown mode, " << commands_sent.finite << " finite garbage\nplant: " << err;
  EXPECT_GE(last_seq, kPeriods) << err;
  EXPECT_EQ(nonfinite_states, 0u) << "the plant applied a non-finite command";
  // Garbage answering the current state: the first to arrive decides the period, the rest are stale.
  const long nonfinite = count_before(err, "non-finite, ");
  const long unknown_mode = count_before(err, "unknown mode;");
  const long undecodable = count_before(err, undecoded(trep::dds::kCommandTopic));
  EXPECT_GT(nonfinite, 0) << err;
  EXPECT_GT(unknown_mode, 0) << err;
  EXPECT_LE(nonfinite + unknown_mode, static_cast<long>(commands_sent.nonfinite));
  EXPECT_EQ(undecodable, static_cast<long>(commands_sent.undecodable));
  const long plans_undecodable = count_before(err, undecoded(trep::dds::kTrajectoryTopic));
  EXPECT_GT(plans_undecodable, 0) << err;
  // Those that decode but set no end are refused in a line each (latched: some are overwritten first).
  EXPECT_GT(plans_before.nonfinite, 0u);
  EXPECT_GT(count_lines(err, ": ignored"), 0u) << err;
  EXPECT_LE(count_lines(err, ": ignored"), plans_before.nonfinite) << err;
  EXPECT_TRUE(processes_on_domain(domain).empty());
}

// A plan that decodes but is malformed (a fuzzed NaN or an unknown segment kind, or no segments):
// the controller refuses it in one line and exits 2, promptly.
TEST(WireFuzz, ControllerRefusesMalformedPlans) {
  const int domain = kDomainMalformedPlan;
  DomainShmGuard shm{domain};
  std::cout << "seed " << kSeed + 3 << "\n";
  PayloadFuzzer fuzzer(kSeed + 3);
  const std::vector<FuzzTopic> topics = fuzz_topics();
  const FuzzTopic& plan = topic_named(topics, trep::dds::kTrajectoryTopic);
  std::vector<Bytes> malformed;
  for (Mutation wanted : {Mutation::NonFinite, Mutation::BadEnum}) {
    for (;;) {
      Mutation kind;
      const Bytes bytes = fuzzer.mutate(plan.valid, plan.layout, kind);
      trep::TrajectoryPlan p;
      if (kind != wanted || !decodes<trep::TrajectoryPlanPubSubType>(as_received(bytes), p)) continue;
      try {
        trep::trajectory::from_message(p);
      } catch (const std::invalid_argument&) {
        malformed.push_back(bytes);
        break;
      }
    }
  }
  trep::TrajectoryPlan empty = valid_plan(0);
  empty.segments().clear();
  malformed.push_back(serialize<trep::TrajectoryPlanPubSubType>(empty));
  for (const Bytes& bytes : malformed) {
    TempDir dir;
    ChildProcess controller("controller", {binary("controller/trep_controller"), "--domain", std::to_string(domain)},
                            {{"TREP_DOMAIN", std::to_string(domain)}}, dir.file("out"), dir.file("err"));
    FuzzWriters fuzz(domain, "fuzz_trajectory", {plan});
    ASSERT_TRUE(fuzz.wait_for_readers(plan.topic, 1));
    fuzz.write(plan.topic, bytes);
    const auto status = controller.wait_for(5s);
    const std::string err = read_file(dir.file("err"));
    ASSERT_TRUE(status) << "the controller went on with a malformed plan:\n" << err;
    EXPECT_EQ(*status, 2) << err;
    EXPECT_EQ(count_lines(err, "trep/trajectory: rejected the plan, stopping: trajectory plan 'fuzz'"), 1) << err;
    EXPECT_EQ(count_lines(err, "error:"), 1) << err;
  }
  EXPECT_TRUE(processes_on_domain(domain).empty());
}

