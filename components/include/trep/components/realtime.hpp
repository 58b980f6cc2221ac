#pragma once
// Real-time scheduling for the processes of a real-time loop (the plant or bridge, the
// controller, the emulated robot): on a loaded 2-core machine, normal scheduling let a woken
// thread wait 10-18 ms behind others, longer than the watchdog allows.
#include <string>
#include <vector>

namespace trep {

struct RealtimeSetup {
  bool fifo = false;    // SCHED_FIFO for this thread and every thread it creates afterwards
  bool locked = false;  // mlockall(MCL_CURRENT | MCL_FUTURE): no page fault in the loop
  std::string note;     // what could not be done and why ("" when both were)
};

// Call first in main, before any thread (DDS included) exists, so that every thread inherits the
// policy. Never fails: what the system refuses (no privilege, RLIMIT_RTPRIO/MEMLOCK) is in `note`.
RealtimeSetup enter_realtime(int priority);

// The summary a program logs: "SCHED_FIFO 80, memory locked" or the warning text.
std::string describe(const RealtimeSetup& setup, int priority);
// Logs describe(): info when both were done, a warning otherwise.
void log_realtime(const RealtimeSetup& setup, int priority);

// The CPUs this thread may run on, in order (its affinity mask; a process inherits its creator's).
std::vector<int> allowed_cpus();
// Restricts the calling thread, and every thread and process it creates from now on, to `cpus`
// (a lockstep graph on one core: its period is one chain of wake-ups, and a wake-up across cores
// costs more than a context switch on this VM). Throws std::invalid_argument naming a CPU that is
// not allowed, or the system's refusal.
void pin_to_cpus(const std::vector<int>& cpus);
// The check pin_to_cpus makes, without pinning.
void check_cpus(const std::vector<int>& cpus);
// The calling thread's affinity set back to `cpus` (a mask allowed_cpus() returned), unchecked:
// a thread pinned to fewer CPUs may widen its mask again.
void restore_cpus(const std::vector<int>& cpus);

}  // namespace trep
