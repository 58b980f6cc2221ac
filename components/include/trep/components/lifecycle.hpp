#pragma once
// The graph's lifecycle on trep/lifecycle: every process reports its own state (one latched
// instance per process), and a supervisor or a tool reads everyone's. Readiness of a graph is
// "every process of it is READY", read from here.
#include <trep.h>
#include <trepPubSubTypes.h>

#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "trep/components/dds.hpp"

namespace trep::lifecycle {

// "starting", "ready", ... (the IDL names without LIFECYCLE_, lower case); "unknown" out of range.
const char* state_name(LifecycleState state);
// FINISHED and FAILED: nothing follows them.
inline bool is_final(LifecycleState state) {
  return state == LifecycleState::LIFECYCLE_FINISHED || state == LifecycleState::LIFECYCLE_FAILED;
}
// "trep_controller ready (answering states)", for messages.
std::string describe(const ProcessStatus& status);

// This process's own status. Reports STARTING on construction; the destructor reports FINISHED
// unless a final state was reported, then waits (bounded) until the readers have it.
class Reporter {
 public:
  Reporter(dds::Participant& participant, std::string process);
  ~Reporter();
  Reporter(const Reporter&) = delete;
  Reporter& operator=(const Reporter&) = delete;

  void report(LifecycleState state, const std::string& reason = "");
  // Runs `body`; an exception escaping it is reported FAILED with its message, then rethrown.
  int run(const std::function<int()>& body);
  LifecycleState state() const;

 private:
  std::string process_;
  mutable std::mutex mutex_;
  ProcessStatus status_;
  dds::Writer<ProcessStatus, ProcessStatusPubSubType> writer_;
};

// The newest status of every process of the graph, as seen by this participant.
class GraphStatus {
 public:
  explicit GraphStatus(dds::Participant& participant);
  std::optional<ProcessStatus> of(const std::string& process) const;
  // The processes of `names` that are not READY or RUNNING yet, each with its status (or "not seen",
  // with how far discovery got: the participant, its lifecycle writer).
  std::vector<std::string> not_ready(const std::vector<std::string>& names) const;

 private:
  dds::Participant& participant_;
  mutable std::mutex mutex_;
  std::map<std::string, ProcessStatus> by_process_;
  dds::Reader<ProcessStatus, ProcessStatusPubSubType> reader_;
};

}  // namespace trep::lifecycle
