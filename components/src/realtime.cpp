#include "trep/components/realtime.hpp"

#include <sched.h>
#include <sys/mman.h>

#include <spdlog/spdlog.h>

#include <cerrno>
#include <cstring>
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

}  // namespace trep
