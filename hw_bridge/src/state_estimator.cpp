#include "trep/hw_bridge/state_estimator.hpp"

#include <Eigen/Cholesky>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "trep/components/config.hpp"
#include "trep/hw_bridge/device_config.hpp"

namespace trep::hw_bridge {
namespace {

constexpr int kMaxCoefficients = StateEstimatorConfig::kMaxDegree + 1;
// Gaps longer than this are all the same: every sample has left every window.
constexpr std::uint64_t kMaxGapPeriods = 1u << 20;
// A fit this badly conditioned (too few distinct sample times for the degree) is not used.
constexpr double kMinReciprocalCondition = 1e-12;

using Gram = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxCoefficients, kMaxCoefficients>;
using Moments = Eigen::Matrix<double, Eigen::Dynamic, 4, 0, kMaxCoefficients, 4>;

struct Range {
  int min, max;
};

Range degree_range(int order) { return {order, StateEstimatorConfig::kMaxDegree}; }
Range window_range(int degree) { return {degree + 2, StateEstimatorConfig::kMaxWindowPeriods}; }
Range lag_range(int window) { return {0, window - 1}; }

void check_fit(const PolynomialFitConfig& f, const char* name, int order) {
  const auto check = [&](const char* field, int value, Range r) {
    if (value < r.min || value > r.max)
      throw std::invalid_argument(fmt::format("{}.{}: must be in [{}, {}], got {}", name, field, r.min, r.max, value));
  };
  check("degree", f.degree, degree_range(order));
  check("window_periods", f.window_periods, window_range(f.degree));
  check("lag_periods", f.lag_periods, lag_range(f.window_periods));
}

PolynomialFitConfig parse_fit(const config::Node& parent, const char* key, PolynomialFitConfig f, int order) {
  if (!parent.has(key)) return f;
  const config::Node n = parent[key];
  expect_keys(n, {"window_periods", "degree", "lag_periods"});
  // Each bound depends on the key before it: degree, then window, then lag.
  if (n.has("degree")) {
    const Range r = degree_range(order);
    f.degree = static_cast<int>(integer_in(n["degree"], r.min, r.max));
  }
  const Range w = window_range(f.degree);
  if (n.has("window_periods")) {
    f.window_periods = static_cast<int>(integer_in(n["window_periods"], w.min, w.max));
  } else if (f.window_periods < w.min) {
    n["degree"].fail(fmt::format("needs window_periods >= {} (the default window is {})", w.min, f.window_periods));
  }
  const Range l = lag_range(f.window_periods);
  if (n.has("lag_periods")) {
    f.lag_periods = static_cast<int>(integer_in(n["lag_periods"], l.min, l.max));
  } else if (f.lag_periods > l.max) {
    n["window_periods"].fail(fmt::format("needs lag_periods <= {} (the default lag is {})", l.max, f.lag_periods));
  }
  return f;
}

bool all_finite(const Measurement& m) { return m.q_rad.allFinite() && std::isfinite(m.base_x_m); }

}  // namespace

void StateEstimatorConfig::validate() const {
  check_fit(rate, "rate", 1);
  check_fit(acceleration, "acceleration", 2);
}

StateEstimator::StateEstimator(const StateEstimatorConfig& config, double period_s)
    : config_(config), period_s_(period_s) {
  config_.validate();
  if (!(period_s > 0) || !std::isfinite(period_s))
    throw std::invalid_argument(fmt::format("StateEstimator: period_s must be > 0, got {}", period_s));
}

double StateEstimator::rate_delay_periods() const { return config_.rate.lag_periods; }
double StateEstimator::acceleration_delay_periods() const { return config_.acceleration.lag_periods; }
double StateEstimator::base_acceleration_delay_periods() const {
  return out_.base_ddx_measured ? 0.0 : acceleration_delay_periods();
}

void StateEstimator::push(std::int64_t k, const Sample& values) {
  head_ = (head_ + 1) % kCapacity;
  k_[head_] = k;
  values_[head_] = values;
  count_ = std::min(count_ + 1, kCapacity);
}

void StateEstimator::reset(const Measurement& first) {
  count_ = 0;
  head_ = 0;
  k_newest_ = 0;
  last_seq_ = first.seq;
  started_ = true;
  out_ = EstimatedState();
  out_.seq = first.seq;
  out_.robot_time_s = first.robot_time_s;
  out_.state.q = first.q_rad;
  out_.state.base_x_m = first.base_x_m;
  out_.base_ddx_measured = config_.use_accelerometer && first.has_base_ddx && std::isfinite(first.base_ddx_m_s2);
  if (out_.base_ddx_measured) out_.base_ddx_m_s2 = first.base_ddx_m_s2;
  if (all_finite(first)) push(0, {first.q_rad[0], first.q_rad[1], first.q_rad[2], first.base_x_m});
}

bool StateEstimator::fit(const PolynomialFitConfig& f, int order, Sample& out) const {
  if (count_ == 0) return false;
  const int coefficients = f.degree + 1;
  // Time in half-windows about the window's middle, so the powers stay near 1 (conditioning).
  const double half = 0.5 * (f.window_periods - 1);
  const double k_mid = static_cast<double>(k_newest_) - half;
  const std::int64_t k_eval = k_newest_ - f.lag_periods;
  const Sample& ref = values_[head_];  // subtracted: q ~ 2 rad against differences of 1e-5 rad

  Gram gram = Gram::Zero(coefficients, coefficients);
  Moments moments = Moments::Zero(coefficients, 4);
  std::array<double, 2 * kMaxCoefficients - 1> power{};
  int n = 0;
  std::int64_t k_oldest = k_newest_;
  for (int i = 0; i < count_; ++i) {
    const int idx = (head_ - i + kCapacity) % kCapacity;
    if (k_newest_ - k_[idx] > f.window_periods - 1) break;  // the ring is in time order
    const double s = (static_cast<double>(k_[idx]) - k_mid) / half;
    power[0] = 1.0;
    for (int j = 1; j < 2 * coefficients - 1; ++j) power[j] = power[j - 1] * s;
    for (int j = 0; j < coefficients; ++j) {
      for (int l = 0; l < coefficients; ++l) gram(j, l) += power[j + l];
      for (int c = 0; c < kChannels; ++c) moments(j, c) += power[j] * (values_[idx][c] - ref[c]);
    }
    k_oldest = k_[idx];
    ++n;
  }
  // Enough samples (half the window, one more than the coefficients) on both sides of the
  // evaluation time: never an extrapolation.
  if (n < coefficients + 1 || 2 * n < f.window_periods || k_oldest > k_eval || k_[head_] < k_eval) return false;
  const Eigen::LDLT<Gram> ldlt(gram);
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > kMinReciprocalCondition)) return false;
  const Moments c = ldlt.solve(moments);

  // d^order/dt^order of sum_j c_j s^j at s_eval; ds/dt = 1 / (half * period).
  const double s_eval = (static_cast<double>(k_eval) - k_mid) / half;
  const double scale = 1.0 / std::pow(half * period_s_, order);
  for (int ch = 0; ch < kChannels; ++ch) {
    double sum = 0.0;
    for (int j = order; j < coefficients; ++j) {
      double falling = 1.0;  // j! / (j - order)!
      for (int r = 0; r < order; ++r) falling *= j - r;
      sum += c(j, ch) * falling * std::pow(s_eval, j - order);
    }
    out[ch] = sum * scale;
  }
  return true;
}

const EstimatedState& StateEstimator::update(const Measurement& m) {
  if (!started_ || m.seq <= last_seq_) {
    reset(m);
    return out_;
  }
  k_newest_ += static_cast<std::int64_t>(std::min(m.seq - last_seq_, kMaxGapPeriods));
  last_seq_ = m.seq;
  out_.seq = m.seq;
  out_.robot_time_s = m.robot_time_s;
  out_.state.q = m.q_rad;
  out_.state.base_x_m = m.base_x_m;
  if (all_finite(m)) push(k_newest_, {m.q_rad[0], m.q_rad[1], m.q_rad[2], m.base_x_m});

  Sample d{};
  out_.rates_valid = fit(config_.rate, 1, d);
  if (out_.rates_valid) {
    out_.state.dq = {d[0], d[1], d[2]};
    out_.state.base_dx_m_s = d[3];
  }
  out_.accelerations_valid = fit(config_.acceleration, 2, d);
  if (out_.accelerations_valid) out_.ddq_rad_s2 = {d[0], d[1], d[2]};
  out_.base_ddx_measured = config_.use_accelerometer && m.has_base_ddx && std::isfinite(m.base_ddx_m_s2);
  if (out_.base_ddx_measured) {
    out_.base_ddx_m_s2 = m.base_ddx_m_s2;
  } else if (out_.accelerations_valid) {
    out_.base_ddx_m_s2 = d[3];
  }
  return out_;
}

StateEstimatorConfig parse_state_estimator_config(const config::Node& root) {
  StateEstimatorConfig c;
  if (!root.has("estimator")) return c;
  const config::Node n = root["estimator"];
  expect_keys(n, {"rate", "acceleration", "use_accelerometer"});
  c.rate = parse_fit(n, "rate", c.rate, 1);
  c.acceleration = parse_fit(n, "acceleration", c.acceleration, 2);
  c.use_accelerometer = n.get_bool("use_accelerometer", c.use_accelerometer);
  return c;
}

StateEstimatorConfig load_state_estimator_config(const std::string& device_yaml_path) {
  return parse_state_estimator_config(config::Node::load_file(device_yaml_path));
}

}  // namespace trep::hw_bridge
