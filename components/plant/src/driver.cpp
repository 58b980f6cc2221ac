#include "trep/plant/driver.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

#include "trep/components/shutdown.hpp"

namespace trep::plant {

using namespace std::chrono_literals;

void SteadyClock::sleep_until(time_point t) { std::this_thread::sleep_until(t); }

void Mailbox::put(std::uint64_t seq, const Command& command) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (seq < expected_) {
      ++stale_;
      return;
    }
    if (seq > expected_) {
      ++unexpected_;
      return;
    }
    command_ = command;
    have_ = true;
  }
  arrived_.notify_all();
}

void Mailbox::expect(std::uint64_t seq) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (seq != expected_) have_ = false;
  expected_ = seq;
}

bool Mailbox::wait_for(std::uint64_t seq, Clock::time_point deadline, Command& out) {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!(have_ && expected_ == seq)) {
    const auto now = std::chrono::steady_clock::now();
    if (Shutdown::requested() || now >= deadline) return false;
    // Short waits so that a shutdown request is seen promptly.
    arrived_.wait_until(lock, std::min(deadline, now + 50ms));
  }
  out = command_;
  return true;
}

std::uint64_t Mailbox::stale() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stale_;
}

std::uint64_t Mailbox::unexpected() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return unexpected_;
}

ClockMode parse_clock_mode(const std::string& name) {
  if (name == "lockstep") return ClockMode::Lockstep;
  if (name == "realtime") return ClockMode::Realtime;
  throw std::invalid_argument("unknown clock mode '" + name + "' (known: lockstep, realtime)");
}

std::string RunReport::summary(double period_s) const {
  std::string text = fmt::format(
      "{} {} steps in {:.3f} s wall (real-time factor {:.2f}); late commands {} ({} before the first, longest burst {}); "
      "rejected commands {} non-finite, {} wrong mode, {} unknown mode; stale {}, unexpected {}, foreign {}; failed state "
      "writes {}; schedule restarted {} times; resent states {}",
      completed ? "completed" : interrupted ? "interrupted after" : "stopped after", periods, wall_s,
      static_cast<double>(periods) * period_s / std::max(wall_s, 1e-9), gate.late, gate.late_before_first, gate.max_late_burst,
      gate.rejected_nonfinite, gate.rejected_mode, invalid_mode_commands, stale_commands, unexpected_commands, foreign_commands, publish_failures,
      schedule_slips, resent_states);
  if (stop != StopReason::None) text += fmt::format("; safe stop ({}) from period {}", to_string(stop), stop_seq);
  if (!fault.empty()) text += "; fault: " + fault;
  return text;
}

PeriodicDriver::PeriodicDriver(Backend& backend, const model::ModelParams& params, const DriverOptions& options,
                               StateSink& sink)
    : backend_(backend),
      params_(params),
      options_(options),
      sink_(sink),
      capabilities_(backend.capabilities()),
      gate_(params, capabilities_, options.watchdog_periods, options.initial_mode),
      run_end_s_(std::numeric_limits<double>::quiet_NaN()) {
  if (options.clock == ClockMode::Lockstep && !capabilities_.lockstep)
    throw std::invalid_argument("this plant cannot run in lockstep (it cannot step on demand): use the real-time clock");
  if (!(options.period_s > 0) || !std::isfinite(options.period_s))
    throw std::invalid_argument("the control period must be finite and > 0");
  if (!(options.deadline_fraction > 0 && options.deadline_fraction <= 1))
    throw std::invalid_argument("the deadline fraction must be in (0, 1]");
  if (!(options.resend_after_s >= 0) || !std::isfinite(options.resend_after_s))
    throw std::invalid_argument("the resend delay must be finite and >= 0");
}

void PeriodicDriver::set_run_end(double end_stamp_s) {
  {
    std::lock_guard<std::mutex> lock(end_mutex_);
    run_end_s_.store(end_stamp_s);
  }
  end_known_.notify_all();
}

void PeriodicDriver::request_stop() { stop_requested_.store(true); }

void PeriodicDriver::fail(const char* what) {
  report_.fault = fmt::format("{}: {}", what, backend_.last_error());
}

bool PeriodicDriver::read_sample() {
  if (backend_.read(sample_) != Status::Ok) {
    fail("cannot read the plant");
    return false;
  }
  if (!have_first_) {
    have_first_ = true;
    if (options_.duration_s > 0) run_end_s_.store(sample_.stamp_s + options_.duration_s);
  }
  return true;
}

bool PeriodicDriver::end_reached() const {
  // Half a period of slack: the state at the end itself is not published (the run covers [start, end)).
  const double end = run_end_s_.load();
  return !std::isnan(end) && sample_.stamp_s >= end - 0.5 * options_.period_s;
}

void PeriodicDriver::publish() {
  report_msg_.seq = k_;
  report_msg_.sample = sample_;
  report_msg_.late_commands = gate_.counters().late;
  report_msg_.safe_stop = safe_stop_last_;
  if (!sink_.publish(report_msg_)) ++report_.publish_failures;
}

bool PeriodicDriver::step(const Command* fresh) {
  if (stop_requested_.load() || sample_.stop_requested) gate_.request_stop();
  const Command& command = gate_.decide(fresh, sample_.state, sample_.periods);
  safe_stop_last_ = gate_.stopped();
  if (safe_stop_last_ && report_.stop == StopReason::None) {
    report_.stop = gate_.stop_reason();
    report_.stop_seq = k_;
  }
  if (backend_.write(command) != Status::Ok) {
    fail("cannot command the plant");
    return false;
  }
  const Status advanced = backend_.advance();
  if (advanced != Status::Ok) {
    fail(advanced == Status::Timeout ? "the plant did not reach the next period in time" : "cannot advance the plant");
    return false;
  }
  ++k_;
  ++report_.periods;
  return read_sample();
}

bool PeriodicDriver::wait_for_run_end(std::chrono::steady_clock::duration stall) {
  const auto deadline = std::chrono::steady_clock::now() + stall;
  std::unique_lock<std::mutex> lock(end_mutex_);
  while (std::isnan(run_end_s_.load())) {
    const auto now = std::chrono::steady_clock::now();
    if (Shutdown::requested()) {
      report_.interrupted = true;
      return false;
    }
    if (now >= deadline) {
      report_.fault = fmt::format("no trajectory plan (the run's end) within {} s of state {}", options_.command_timeout_s,
                                  k_ - 1);
      return false;
    }
    // Short waits so that a shutdown request is seen promptly.
    end_known_.wait_until(lock, std::min(deadline, now + 20ms));
  }
  return true;
}

bool PeriodicDriver::await_answer(CommandInbox& inbox, std::chrono::steady_clock::duration stall, Command& out) {
  const auto give_up = std::chrono::steady_clock::now() + stall;
  const auto resend_after = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(options_.resend_after_s));
  for (;;) {
    const auto now = std::chrono::steady_clock::now();
    const auto until = options_.resend_after_s > 0 ? std::min(give_up, now + resend_after) : give_up;
    if (inbox.wait_for(k_, until, out)) return true;
    if (Shutdown::requested() || std::chrono::steady_clock::now() >= give_up) return false;
    // The same state again: its seq tells the controller to repeat its answer, not to step its law.
    publish();
    ++report_.resent_states;
  }
}

RunReport PeriodicDriver::run_lockstep(CommandInbox& inbox) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto stall = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(options_.command_timeout_s));
  bool ok = read_sample();
  while (ok) {
    if (Shutdown::requested()) {
      report_.interrupted = true;
      break;
    }
    // State 0 goes out before the plan exists (the plan is anchored at it); the next ones once
    // its end is known, so that no state past the end is published.
    if (k_ > 0 && !wait_for_run_end(stall)) break;
    if (end_reached()) {
      report_.completed = true;
      break;
    }
    inbox.expect(k_);
    publish();  // no lock held: an answer may arrive inside this call (intra-process delivery)
    Command fresh;
    if (!await_answer(inbox, stall, fresh)) {
      if (Shutdown::requested()) {
        report_.interrupted = true;
      } else {
        report_.fault = fmt::format("no command answering state {} within {} s", k_, options_.command_timeout_s);
        // A reliable reader that stopped acknowledging (e.g. gone without its removal reaching this
        // participant) fills the writer's history: the states then never left.
        if (report_.publish_failures > 0)
          report_.fault += fmt::format(" ({} state writes failed: a reader stopped acknowledging and the state writer's "
                                       "history is full)", report_.publish_failures);
      }
      break;
    }
    ok = step(&fresh);
  }
  report_.gate = gate_.counters();
  report_.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report_;
}

RunReport PeriodicDriver::run_realtime(Clock& clock, CommandInbox& inbox) {
  const auto period = std::chrono::duration_cast<Clock::time_point::duration>(
      std::chrono::duration<double>(options_.period_s));
  const auto deadline_after = std::chrono::duration_cast<Clock::time_point::duration>(
      std::chrono::duration<double>(options_.period_s * options_.deadline_fraction));
  const Clock::time_point t_start = clock.now();
  Clock::time_point t0 = t_start;  // the schedule's origin: tick k is at t0 + k period
  bool ok = read_sample();
  while (ok) {
    if (Shutdown::requested()) {
      report_.interrupted = true;
      break;
    }
    if (end_reached()) {
      report_.completed = true;
      break;
    }
    inbox.expect(k_);
    publish();
    // The deadline runs from the state going out: a plant that woke late does not blame the controller.
    Command fresh;
    const bool on_time = inbox.wait_for(k_, clock.now() + deadline_after, fresh);
    if (Shutdown::requested()) {
      report_.interrupted = true;
      break;
    }
    ok = step(on_time ? &fresh : nullptr);
    if (ok && !capabilities_.paced_by_device) {
      // Behind by more than a period (this process, or the machine, stalled): start the schedule
      // again from now, as a robot would go on at its own rate. Rushing the missed periods would
      // publish states faster than any controller answers, each one late.
      const Clock::time_point tick = t0 + static_cast<Clock::time_point::rep>(k_) * period;
      if (clock.now() - tick > period) {
        t0 = clock.now() - static_cast<Clock::time_point::rep>(k_) * period;
        ++report_.schedule_slips;
      } else {
        clock.sleep_until(tick);
      }
    }
  }
  report_.gate = gate_.counters();
  report_.wall_s = std::chrono::duration<double>(clock.now() - t_start).count();
  return report_;
}

}  // namespace trep::plant
