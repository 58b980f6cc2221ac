#include "trep/hw_bridge/conversions.hpp"

#include <algorithm>
#include <cmath>

namespace trep::hw_bridge {

Measurement measure(const SensorPacket& p, const DeviceConfig& c) noexcept {
  Measurement m;
  m.seq = p.seq;
  m.robot_time_ns = p.robot_time_ns;
  m.robot_time_s = static_cast<double>(p.robot_time_ns) * 1e-9;
  for (int j = 0; j < 3; ++j)
    m.q_rad[j] = (static_cast<double>(p.encoder_counts[j]) - c.encoder_zero_offset_counts[j]) / c.encoder_counts_per_rad[j];
  m.base_x_m = (p.gauge_counts - c.gauge_offset_counts) / c.gauge_counts_per_m;
  m.gauge_saturated = p.gauge_counts <= c.gauge_adc_min_counts || p.gauge_counts >= c.gauge_adc_max_counts;
  m.has_base_ddx = p.has_accelerometer();
  m.base_ddx_m_s2 = m.has_base_ddx ? (p.accel_counts - c.accel_offset_counts) / c.accel_counts_per_m_s2 : 0.0;
  return m;
}

std::uint8_t limit_violations(const Measurement& m, const DeviceConfig& c) noexcept {
  std::uint8_t bits = 0;
  for (int j = 0; j < 3; ++j)
    if (!(m.q_rad[j] >= c.q_min_rad[j] && m.q_rad[j] <= c.q_max_rad[j])) bits |= violation::joint(j);
  if (!(std::abs(m.base_x_m) <= c.base_x_max_m)) bits |= violation::kBase;
  if (m.gauge_saturated) bits |= violation::kGaugeSaturated;
  return bits;
}

std::uint8_t limit_rates(const model::Vec3& dq, const model::Vec3& q, const DeviceConfig& c, model::Vec3& out,
                         std::uint8_t& enable_bits) noexcept {
  std::uint8_t changed = 0;
  for (int j = 0; j < 3; ++j) {
    double v = dq[j];
    if (!std::isfinite(v)) {
      v = 0;
      enable_bits = static_cast<std::uint8_t>(enable_bits & ~(1u << j));
    } else {
      v = std::clamp(v, -c.dq_max_rad_s[j], c.dq_max_rad_s[j]);
      // At a limit only motion back into the range is allowed.
      if ((q[j] >= c.q_max_rad[j] && v > 0) || (q[j] <= c.q_min_rad[j] && v < 0)) v = 0;
    }
    if (!(v == dq[j])) changed |= static_cast<std::uint8_t>(1u << j);
    out[j] = v;
  }
  return changed;
}

CommandPacket to_command(std::uint64_t seq, const Measurement& answering, const model::Vec3& dq_rad_s,
                         std::uint8_t enable_bits, const DeviceConfig& config, std::uint8_t* limited_joints) noexcept {
  CommandPacket c;
  c.seq = seq;
  c.answers_seq = answering.seq;
  c.answers_robot_time_ns = answering.robot_time_ns;
  c.enable_bits = static_cast<std::uint8_t>(enable_bits & kEnableAll);
  model::Vec3 dq;
  const std::uint8_t changed = limit_rates(dq_rad_s, answering.q_rad, config, dq, c.enable_bits);
  for (int j = 0; j < 3; ++j) c.joint_rate_rad_s[j] = dq[j];
  if (limited_joints != nullptr) *limited_joints = changed;
  return c;
}

std::int32_t quantize(double value, double counts_per_unit, double offset_counts, std::int32_t min_counts,
                      std::int32_t max_counts) noexcept {
  const double counts = std::round(value * counts_per_unit + offset_counts);
  if (!(counts > min_counts)) return min_counts;  // NaN reads as the low end
  if (counts >= max_counts) return max_counts;
  return static_cast<std::int32_t>(counts);
}

std::int32_t encoder_counts(double q_rad, int joint, const DeviceConfig& c) noexcept {
  return quantize(q_rad, c.encoder_counts_per_rad[joint], c.encoder_zero_offset_counts[joint], INT32_MIN, INT32_MAX);
}

std::int32_t gauge_counts(double base_x_m, double offset_counts, double noise_counts, const DeviceConfig& c) noexcept {
  return quantize(base_x_m, c.gauge_counts_per_m, offset_counts + noise_counts, c.gauge_adc_min_counts,
                  c.gauge_adc_max_counts);
}

std::int32_t accel_counts(double base_ddx_m_s2, const DeviceConfig& c) noexcept {
  return quantize(base_ddx_m_s2, c.accel_counts_per_m_s2, c.accel_offset_counts, INT32_MIN, INT32_MAX);
}

void GaugeTare::add(std::int32_t raw, const DeviceConfig& c) noexcept {
  if (done()) return;
  if (raw <= c.gauge_adc_min_counts || raw >= c.gauge_adc_max_counts) saturated_ = true;
  ++n_;
  const double delta = raw - mean_;
  mean_ += delta / n_;
  m2_ += delta * (raw - mean_);
}

double GaugeTare::noise_counts() const { return n_ > 1 ? std::sqrt(m2_ / (n_ - 1)) : 0.0; }

model::Vec3 homing_rates(const model::Vec3& q, const model::Vec3& target, const model::Vec3& previous, double dt_s,
                         const DeviceConfig& c) noexcept {
  model::Vec3 rate = model::Vec3::Zero();
  if (!homed(q, target, c)) {
    rate = c.homing_gain_1_s * (target - q);
    const double peak = rate.cwiseAbs().maxCoeff();
    if (peak > c.homing_max_rate_rad_s) rate *= c.homing_max_rate_rad_s / peak;
  }
  // Limit the change as one vector too, so the joints keep moving on one line.
  const model::Vec3 change = rate - previous;
  const double max_change = c.homing_max_accel_rad_s2 * dt_s;
  const double peak_change = change.cwiseAbs().maxCoeff();
  if (peak_change > max_change) rate = previous + change * (max_change / peak_change);
  return rate;
}

bool homed(const model::Vec3& q, const model::Vec3& target, const DeviceConfig& c) noexcept {
  return ((q - target).cwiseAbs().array() <= c.homing_tolerance_rad).all();
}

bool within_joint_limits(const model::Vec3& q, const DeviceConfig& c) noexcept {
  return (q.array() >= c.q_min_rad.array()).all() && (q.array() <= c.q_max_rad.array()).all();
}

}  // namespace trep::hw_bridge
