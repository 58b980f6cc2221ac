#pragma once
// Clean shutdown on SIGINT/SIGTERM: the signals are blocked in every thread and taken by one
// watcher thread, so the rest of the program waits on a condition variable, never in a handler.
#include <chrono>
#include <functional>

namespace trep {

class Shutdown {
 public:
  // Call first in main, before any thread (DDS included) exists, so all threads inherit the mask.
  static void install();
  static bool requested();
  // Sleeps up to `timeout`; returns true as soon as shutdown is requested.
  static bool wait_for(std::chrono::nanoseconds timeout);
  static void wait();
  // Requests shutdown from inside the program (e.g. the run is complete).
  static void request();
  // The signal that asked for shutdown, 0 if none.
  static int signal_number();
};

enum class WaitOutcome { Done, TimedOut, Shutdown };
// Polls `done` (every few ms) until it holds, `timeout` passes or shutdown is requested: the
// bounded, Ctrl-C-aware wait of every start-up stage.
WaitOutcome wait_until(const std::function<bool()>& done, std::chrono::nanoseconds timeout);

}  // namespace trep
