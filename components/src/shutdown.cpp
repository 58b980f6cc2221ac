#include "trep/components/shutdown.hpp"

#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>

namespace trep {
namespace {
std::mutex g_mutex;
std::condition_variable g_changed;
std::atomic<bool> g_requested{false};
std::atomic<int> g_signal{0};
}  // namespace

void Shutdown::install() {
  static std::once_flag once;
  std::call_once(once, [] {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
    std::thread([set] {
      int sig = 0;
      while (sigwait(&set, &sig) == 0) {
        g_signal = sig;
        request();
      }
    }).detach();
  });
}

bool Shutdown::requested() { return g_requested.load(); }

void Shutdown::request() {
  // Notified under the lock: the signal thread is detached, and a waiter that saw the request may
  // return from main and destroy g_changed; it cannot before this thread has let go of g_mutex.
  std::lock_guard<std::mutex> lock(g_mutex);
  g_requested = true;
  g_changed.notify_all();
}

bool Shutdown::wait_for(std::chrono::nanoseconds timeout) {
  std::unique_lock<std::mutex> lock(g_mutex);
  return g_changed.wait_for(lock, timeout, [] { return g_requested.load(); });
}

void Shutdown::wait() {
  std::unique_lock<std::mutex> lock(g_mutex);
  g_changed.wait(lock, [] { return g_requested.load(); });
}

int Shutdown::signal_number() { return g_signal.load(); }

WaitOutcome wait_until(const std::function<bool()>& done, std::chrono::nanoseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (Shutdown::requested()) return WaitOutcome::Shutdown;
    if (std::chrono::steady_clock::now() >= deadline) return WaitOutcome::TimedOut;
    Shutdown::wait_for(std::chrono::milliseconds(5));
  }
  return WaitOutcome::Done;
}

}  // namespace trep
