// The emulator's pieces that need no plant: config, drive supervisor, delay line, histogram,
// applied log, e-stop input.
#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "trep/components/config.hpp"
#include "trep/hw_bridge/emulator.hpp"

namespace trep::hw_bridge {

EmulatorConfig load_emulator_config(const std::string& path) {
  return parse_emulator_config(config::Node::load_file(path));
}

EmulatorConfig parse_emulator_config(const config::Node& root) {
  expect_keys(root, {"seed", "robot_clock_start_s", "paced_timeout_s", "gauge", "accelerometer", "transport",
                     "log_flush_lines"});
  EmulatorConfig c;
  c.seed = static_cast<std::uint64_t>(integer_in(root["seed"], 0, 2147483647L));
  c.robot_clock_start_s = number_in(root["robot_clock_start_s"], 0.0, 1e9);
  c.paced_timeout_s = number_in(root["paced_timeout_s"], 1e-3, 60.0);
  const config::Node gauge = root["gauge"];
  expect_keys(gauge, {"noise_counts", "offset_counts"});
  c.gauge_noise_counts = number_in(gauge["noise_counts"], 0.0, 1e6);
  c.gauge_offset_counts = number_in(gauge["offset_counts"], -2147483647.0, 2147483647.0);
  const config::Node accel = root["accelerometer"];
  expect_keys(accel, {"noise_m_s2"});
  c.accel_noise_m_s2 = number_in(accel["noise_m_s2"], 0.0, 1e3);
  const config::Node transport = root["transport"];
  expect_keys(transport, {"delay_us", "loss_probability"});
  c.delay_s = number_in(transport["delay_us"], 0.0, 1e6) * 1e-6;
  c.loss_probability = number_in(transport["loss_probability"], 0.0, 1.0);
  c.log_flush_lines = static_cast<std::uint32_t>(integer_in(root["log_flush_lines"], 1, 100000));
  return c;
}

DriveSupervisor::DriveSupervisor(const DeviceConfig& device) : device_(device) {}

void DriveSupervisor::stop(std::uint64_t sensor_seq) noexcept {
  armed_ = false;
  held_ = CommandPacket();
  output_bits_ = 0;
  stop_reported_seq_ = sensor_seq;
}

void DriveSupervisor::command(const CommandPacket& c) noexcept {
  fresh_ = true;
  // Re-arming: the bridge has seen the stop (it answers a packet reporting it) and asks for nothing.
  if (!armed_ && !estop_input_ && c.enable_bits == 0 && stop_reported_seq_ != 0 && c.answers_seq >= stop_reported_seq_) {
    armed_ = true;
    watchdog_latched_ = estop_latched_ = false;
  }
  held_ = c;
}

void DriveSupervisor::begin_period(bool estop_pressed, std::uint64_t sensor_seq) noexcept {
  missed_periods_ = fresh_ ? 0 : missed_periods_ + 1;
  fresh_ = false;
  if (stop_reported_seq_ == 0) stop(sensor_seq);  // the first period: stopped since start-up
  if (estop_pressed && !estop_latched_) {
    estop_latched_ = true;
    stop(sensor_seq);
  } else if (!estop_pressed && estop_input_) {
    stop_reported_seq_ = sensor_seq;  // the re-arming command must answer a packet showing the release
  }
  estop_input_ = estop_pressed;
  if (armed_ && missed_periods_ >= device_.watchdog_periods) {
    watchdog_latched_ = true;
    ++watchdog_trips_;
    stop(sensor_seq);
  }
}

DriveSupervisor::Output DriveSupervisor::output(const model::Vec3& q) noexcept {
  Output out;
  output_bits_ = 0;
  for (int j = 0; j < 3; ++j)
    if (q[j] >= device_.q_max_rad[j] || q[j] <= device_.q_min_rad[j]) output_bits_ |= amp_status::kJointLimit;
  if (!armed_ || held_.seq == 0) return out;
  out.enabled = held_.enable_bits;
  out.command_seq = held_.seq;
  out.answers_seq = held_.answers_seq;
  for (int j = 0; j < 3; ++j) {
    if ((out.enabled & (1u << j)) == 0) continue;
    double v = held_.joint_rate_rad_s[j];
    if (std::abs(v) > device_.dq_max_rad_s[j]) {
      v = std::clamp(v, -device_.dq_max_rad_s[j], device_.dq_max_rad_s[j]);
      output_bits_ |= amp_status::kRateClamped;
    }
    // The robot's own soft limit: no motion further out of the range.
    if ((q[j] >= device_.q_max_rad[j] && v > 0) || (q[j] <= device_.q_min_rad[j] && v < 0)) v = 0;
    out.dq_ref_rad_s[j] = v;
  }
  output_bits_ |= out.enabled;
  return out;
}

std::uint16_t DriveSupervisor::status() const {
  std::uint16_t s = output_bits_;
  if (armed_) s |= amp_status::kArmed;
  if (watchdog_latched_) s |= amp_status::kWatchdogTripped;
  if (estop_latched_) s |= amp_status::kEstopLatched;
  return s;
}

bool DelayLine::push(std::int64_t release_ns, const std::uint8_t* data, std::size_t length,
                     const Endpoint& from) noexcept {
  if (count_ == kCapacity) return false;
  Entry& e = ring_[(head_ + count_) % kCapacity];
  e.release_ns = release_ns;
  e.length = length;
  e.from = from;
  std::copy_n(data, std::min(length, e.bytes.size()), e.bytes.begin());
  ++count_;
  return true;
}

const DelayLine::Entry* DelayLine::due(std::int64_t now_ns) const noexcept {
  if (count_ == 0 || ring_[head_].release_ns > now_ns) return nullptr;
  return &ring_[head_];
}

void DelayLine::pop() noexcept {
  if (count_ == 0) return;
  head_ = (head_ + 1) % kCapacity;
  --count_;
}

std::optional<std::int64_t> DelayLine::next_release_ns() const noexcept {
  if (count_ == 0) return std::nullopt;
  return ring_[head_].release_ns;
}

const char* AppliedLog::header() {
  return "seq,robot_time_ns,command_seq,answers_seq,enable_bits,estop,watchdog_tripped,armed,status,"
         "dq_ref0,dq_ref1,dq_ref2,q0,q1,q2,dq0,dq1,dq2,base_x_m,tau0,tau1,tau2\n";
}

AppliedLog::AppliedLog(const std::string& path, std::uint32_t flush_lines) : flush_lines_(flush_lines) {
  if (path.empty()) return;
  fd_ = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error(fmt::format("cannot write log {}: {}", path, std::strerror(errno)));
  buffer_.resize(kBufferBytes);
  const std::size_t n = std::strlen(header());
  std::copy_n(header(), n, buffer_.begin());
  used_ = n;
}

AppliedLog::~AppliedLog() {
  flush();
  if (fd_ >= 0) close(fd_);
}

void AppliedLog::add(const Line& l) noexcept {
  if (fd_ < 0) return;
  constexpr std::size_t kMaxLine = 1024;
  if (buffer_.size() - used_ < kMaxLine) flush();
  const auto r = fmt::format_to_n(
      buffer_.data() + used_, buffer_.size() - used_ - 1,
      "{},{},{},{},{},{:d},{:d},{:d},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", l.seq, l.robot_time_ns,
      l.command_seq, l.answers_seq, l.enable_bits, l.estop, l.watchdog_tripped, l.armed, l.status, l.dq_ref[0],
      l.dq_ref[1], l.dq_ref[2], l.q[0], l.q[1], l.q[2], l.dq[0], l.dq[1], l.dq[2], l.base_x_m, l.tau_nm[0],
      l.tau_nm[1], l.tau_nm[2]);
  used_ += r.size;
  if (++pending_lines_ >= flush_lines_) flush();
}

void AppliedLog::flush() noexcept {
  pending_lines_ = 0;
  std::size_t done = 0;
  while (fd_ >= 0 && done < used_) {
    const ssize_t n = write(fd_, buffer_.data() + done, used_ - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      failed_ = true;
      break;
    }
    done += static_cast<std::size_t>(n);
  }
  used_ = 0;
}

namespace {
std::atomic<bool> g_estop_pressed{false};
std::atomic<std::uint64_t> g_estop_presses{0};
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<std::uint64_t>::is_always_lock_free,
              "the signal handler needs lock-free atomics");

extern "C" void on_estop_signal(int sig) {
  if (sig == SIGUSR1) {
    EstopInput::press();
  } else {
    EstopInput::release();
  }
}
}  // namespace

void EstopInput::install() {
  struct sigaction action {};
  action.sa_handler = on_estop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  sigaction(SIGUSR1, &action, nullptr);
  sigaction(SIGUSR2, &action, nullptr);
}

bool EstopInput::pressed() { return g_estop_pressed.load(); }
std::uint64_t EstopInput::presses() { return g_estop_presses.load(); }
void EstopInput::press() {
  if (!g_estop_pressed.exchange(true)) g_estop_presses.fetch_add(1);
}
void EstopInput::release() { g_estop_pressed.store(false); }

}  // namespace trep::hw_bridge
