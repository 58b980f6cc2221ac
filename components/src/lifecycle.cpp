#include "trep/components/lifecycle.hpp"

#include <algorithm>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <exception>

namespace trep::lifecycle {
namespace {

std::string host_name() {
  std::array<char, 256> name{};
  return gethostname(name.data(), name.size() - 1) == 0 ? std::string(name.data()) : std::string();
}

double wall_clock_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

const char* state_name(LifecycleState state) {
  switch (state) {
    case LifecycleState::LIFECYCLE_STARTING: return "starting";
    case LifecycleState::LIFECYCLE_READY: return "ready";
    case LifecycleState::LIFECYCLE_RUNNING: return "running";
    case LifecycleState::LIFECYCLE_STOPPING: return "stopping";
    case LifecycleState::LIFECYCLE_FINISHED: return "finished";
    case LifecycleState::LIFECYCLE_FAILED: return "failed";
  }
  return "unknown";
}

std::string describe(const ProcessStatus& status) {
  return status.reason().empty() ? fmt::format("{} {}", status.process(), state_name(status.state()))
                                 : fmt::format("{} {} ({})", status.process(), state_name(status.state()), status.reason());
}

Reporter::Reporter(dds::Participant& participant, std::string process)
    : process_(std::move(process)),
      writer_(participant, topics::kLifecycle.name, topics::kLifecycle.writer_profile) {
  status_.process(process_);
  status_.pid(static_cast<int32_t>(getpid()));
  status_.host(host_name());
  report(LifecycleState::LIFECYCLE_STARTING);
}

Reporter::~Reporter() {
  if (!is_final(state())) report(LifecycleState::LIFECYCLE_FINISHED);
  // The supervisor learns how this process ended only if its last status gets out.
  if (!dds::wait_for_acknowledgments(dds::kAcknowledgmentBudget, writer_))
    spdlog::debug("the last lifecycle status was not acknowledged by every reader");
}

void Reporter::report(LifecycleState state, const std::string& reason) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (is_final(status_.state())) return;  // a final state is the last word
  status_.state(state);
  status_.reason(reason);
  status_.stamp_s(wall_clock_s());
  spdlog::debug("lifecycle: {}", describe(status_));
  if (!writer_.write(status_)) spdlog::warn("could not publish the lifecycle status '{}'", state_name(state));
}

int Reporter::run(const std::function<int()>& body) {
  try {
    return body();
  } catch (const std::exception& e) {
    report(LifecycleState::LIFECYCLE_FAILED, e.what());
    throw;
  }
}

LifecycleState Reporter::state() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_.state();
}

GraphStatus::GraphStatus(dds::Participant& participant)
    : participant_(participant),
      reader_(participant, topics::kLifecycle.name, topics::kLifecycle.reader_profile,
              [this](const ProcessStatus& status, const auto&) {
                std::lock_guard<std::mutex> lock(mutex_);
                by_process_[status.process()] = status;
              }) {}

std::optional<ProcessStatus> GraphStatus::of(const std::string& process) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = by_process_.find(process);
  if (it == by_process_.end()) return std::nullopt;
  return it->second;
}

std::vector<std::string> GraphStatus::not_ready(const std::vector<std::string>& names) const {
  std::vector<std::string> out;
  for (const std::string& name : names) {
    const std::optional<ProcessStatus> status = of(name);
    if (!status) {
      const std::vector<std::string> writers = reader_.matched_participants();
      const bool writer_matched = std::find(writers.begin(), writers.end(), name) != writers.end();
      const int discovered = participant_.participants_in_graph(name);
      out.push_back(name + " not seen" +
                    (writer_matched  ? std::string(" (its lifecycle writer matched, no status received)")
                     : discovered > 0 ? fmt::format(" ({} participant{} named {} of this graph discovered, no lifecycle "
                                                    "writer of {} matched)",
                                                    discovered, discovered == 1 ? "" : "s", name,
                                                    discovered == 1 ? "it" : "them")
                                      : " (no participant named " + name + " of this graph discovered)"));
    } else if (status->state() != LifecycleState::LIFECYCLE_READY && status->state() != LifecycleState::LIFECYCLE_RUNNING) {
      out.push_back(describe(*status));
    }
  }
  return out;
}

}  // namespace trep::lifecycle
