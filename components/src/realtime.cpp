#include "trep/components/realtime.hpp"

#include <sched.h>
#include <sys/mman.h>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

namespace trep {

RealtimeSetup enter_realtime(int priority) {
  RealtimeSetup s;
  sched_param param{};
  param.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &param) == 0) {
    s.fifo = true;
  } else {
    s.note = std::string("SCHED_FIFO refused (") + std::strerror(errno) + ")";
  }
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
    s.locked = true;
  } else {
    s.note += std::string(s.note.empty() ? "" : "; ") + "mlockall refused (" + std::strerror(errno) + ")";
  }
  return s;
}

std::string describe(const RealtimeSetup& setup, int priority) {
  std::string text = setup.fifo ? "SCHED_FIFO " + std::to_string(priority) : "normal scheduling";
  text += setup.locked ? ", memory locked" : ", memory not locked";
  if (!setup.note.empty()) text += ": " + setup.note + "; real-time periods may be late under load";
  return text;
}

void log_realtime(const RealtimeSetup& setup, int priority) {
  if (setup.note.empty()) {
    spdlog::info("real-time scheduling: {}", describe(setup, priority));
  } else {
    spdlog::warn("real-time scheduling: {}", describe(setup, priority));
  }
}

std::vector<int> allowed_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<int> cpus;
  if (sched_getaffinity(0, sizeof set, &set) == 0)
    for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu)
      if (CPU_ISSET(cpu, &set)) cpus.push_back(cpu);
  return cpus;
}

void check_cpus(const std::vector<int>& cpus) {
  if (cpus.empty()) throw std::invalid_argument("no CPU given");
  const std::vector<int> allowed = allowed_cpus();
  for (const int cpu : cpus)
    if (std::find(allowed.begin(), allowed.end(), cpu) == allowed.end())
      throw std::invalid_argument(fmt::format("CPU {} is not one this process may run on ({})", cpu, fmt::join(allowed, ", ")));
}

void pin_to_cpus(const std::vector<int>& cpus) {
  check_cpus(cpus);
  restore_cpus(cpus);
}

void restore_cpus(const std::vector<int>& cpus) {
  cpu_set_t set;
  CPU_ZERO(&set);
  for (const int cpu : cpus) CPU_SET(cpu, &set);
  if (sched_setaffinity(0, sizeof set, &set) != 0)
    throw std::invalid_argument(fmt::format("cannot pin to CPUs {}: {}", fmt::join(cpus, ", "), std::strerror(errno)));
}

}  // namespace trep
