#include "trep/components/exit_guard.hpp"

#include <errno.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <thread>

namespace trep {
namespace {
std::atomic<bool> g_container_guards{false};
}  // namespace

void leave_teardown_guard_to_container() { g_container_guards = true; }

void exit_if_teardown_hangs(int code, std::chrono::milliseconds limit) {
  if (g_container_guards) return;
  std::thread([code, limit] {
    std::this_thread::sleep_for(limit);
    std::fprintf(stderr, "%s: warning: DDS teardown still blocked after %.1f s (Fast DDS 2.9 writer deletion); exiting\n",
                 program_invocation_short_name, limit.count() / 1000.0);
    std::fflush(stdout);
    std::fflush(stderr);
    _exit(code);
  }).detach();
}

}  // namespace trep
