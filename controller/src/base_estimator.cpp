#include "trep/controller/base_estimator.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

namespace trep::controller {
namespace {
// Below this the base hardly moves: its row carries mostly rounding and sensor noise, not K_b and D_b.
constexpr double kMinDeflection_m = 1e-6;
constexpr double kMinRate_m_s = 1e-5;
constexpr long kMinSamples = 200;
// Initial covariance: a prior so weak that a few samples override it.
constexpr double kInitialCovariance = 1e12;
// Lost states up to this many in a row are filled in; a longer gap restarts the filters.
constexpr std::uint64_t kMaxFilledPeriods = 20;
// F is four real poles at one frequency (critically damped: no ringing, so it settles fast after
// a restart, when it sees a signal that did not start at rest); its -3 dB corner is filter_hz.
const double kPoleOverCorner = 1.0 / std::sqrt(std::pow(2.0, 0.25) - 1.0);
constexpr double kSectionQ = 0.5;  // each section a double real pole
// Rows are used once F's restart transient (t^3 e^(-t / tau)) is below 1e-5 of its start.
constexpr double kSettleTimeConstants = 25.0;
}  // namespace

void BaseEstimator::Biquad::rest_at(double x) {
  s2 = (b2 - a2) * x;
  s1 = (b1 - a1) * x + s2;
}

double BaseEstimator::Biquad::step(double x) {
  const double y = b0 * x + s1;
  s1 = b1 * x - a1 * y + s2;
  s2 = b2 * x - a2 * y;
  return y;
}

void BaseEstimator::LowPass::rest_at(double x) {
  for (Biquad& s : sections) s.rest_at(x);
  out.fill(x);
}

void BaseEstimator::LowPass::step(double x) {
  for (Biquad& s : sections) x = s.step(x);
  out = {x, out[0], out[1]};
}

BaseEstimator::BaseEstimator(double forgetting) : BaseEstimator(BaseEstimatorOptions{forgetting}) {}

BaseEstimator::BaseEstimator(const BaseEstimatorOptions& o) : options_(o) {
  if (!(o.forgetting > 0 && o.forgetting <= 1))
    throw std::invalid_argument(fmt::format("BaseEstimator: forgetting must be in (0, 1], got {}", o.forgetting));
  if (!(o.period_s > 0 && std::isfinite(o.period_s)))
    throw std::invalid_argument(fmt::format("BaseEstimator: period_s must be > 0, got {}", o.period_s));
  if (!(o.filter_hz > 0 && o.filter_hz * o.period_s <= 0.05))
    throw std::invalid_argument(
        fmt::format("BaseEstimator: filter_hz must be in (0, {}] (a twentieth of the rate), got {}", 0.05 / o.period_s,
                    o.filter_hz));
  // RBJ low-pass sections (bilinear transform, pole frequency prewarped).
  const double pole_hz = kPoleOverCorner * o.filter_hz;
  const double w0 = 2 * M_PI * pole_hz * o.period_s;
  for (int i = 0; i < 2; ++i) {
    const double alpha = std::sin(w0) / (2 * kSectionQ);
    const double a0 = 1 + alpha;
    for (LowPass* f : {&com_filter_, &base_filter_}) {
      Biquad& s = f->sections[i];
      s.b0 = s.b2 = (1 - std::cos(w0)) / 2 / a0;
      s.b1 = (1 - std::cos(w0)) / a0;
      s.a1 = -2 * std::cos(w0) / a0;
      s.a2 = (1 - alpha) / a0;
    }
  }
  settle_periods_ = static_cast<int>(std::ceil(kSettleTimeConstants / (2 * M_PI * pole_hz * o.period_s)));
  reset();
}

void BaseEstimator::reset() {
  theta_.setZero();
  P_ = Eigen::Matrix3d::Identity() * kInitialCovariance;
  samples_ = 0;
  since_restart_ = -1;
  last_seq_ = 0;
}

void BaseEstimator::restart(double com_x_m, double base_x_m) {
  com_origin_m_ = com_x_m;
  com_filter_.rest_at(0.0);
  base_filter_.rest_at(base_x_m);
  since_restart_ = 0;
}

void BaseEstimator::update(const model::ModelParams& params, const model::RobotState& s, const model::Vec3& /*ddq*/,
                           double /*base_ddx_m_s2*/, std::uint64_t seq) {
  const std::uint64_t previous_seq = last_seq_;
  last_seq_ = seq;
  if (!(std::isfinite(s.base_x_m) && s.q.allFinite())) {
    since_restart_ = -1;
    return;
  }
  const double com_x_m = model::com_position(params, s.base_x_m, s.q)[0];
  const bool known = seq != 0 && previous_seq != 0;
  const std::uint64_t missing = known && seq > previous_seq ? seq - previous_seq - 1 : 0;
  if (since_restart_ < 0 || (known && seq <= previous_seq) || missing > kMaxFilledPeriods) {
    restart(com_x_m, s.base_x_m);
    last_com_x_m_ = com_x_m;
    last_base_x_m_ = s.base_x_m;
    return;
  }
  // A few lost states: the filters get straight lines across the gap (their error, T^2 x''/8 for
  // one lost period, is far below the sensors' noise); no regression rows for them.
  for (std::uint64_t i = 1; i <= missing; ++i) {
    const double f = static_cast<double>(i) / static_cast<double>(missing + 1);
    com_filter_.step(last_com_x_m_ + f * (com_x_m - last_com_x_m_) - com_origin_m_);
    base_filter_.step(last_base_x_m_ + f * (s.base_x_m - last_base_x_m_));
    ++since_restart_;
  }
  last_com_x_m_ = com_x_m;
  last_base_x_m_ = s.base_x_m;
  com_filter_.step(com_x_m - com_origin_m_);
  base_filter_.step(s.base_x_m);
  if (++since_restart_ < settle_periods_) return;

  // Central differences about the middle of the newest three filtered samples.
  const double T = options_.period_s;
  const std::array<double, 3>& c = com_filter_.out;
  const std::array<double, 3>& b = base_filter_.out;
  const double y = -params.total_mass_kg() * (c[0] - 2 * c[1] + c[2]) / (T * T);
  const Eigen::Vector3d phi(b[1], (b[0] - b[2]) / (2 * T), 1.0);
  if (std::abs(phi[0]) < kMinDeflection_m && std::abs(phi[1]) < kMinRate_m_s) return;
  const Eigen::Vector3d P_phi = P_ * phi;
  const Eigen::Vector3d gain = P_phi / (options_.forgetting + phi.dot(P_phi));
  theta_ += gain * (y - phi.dot(theta_));
  P_ = (P_ - gain * P_phi.transpose()) / options_.forgetting;
  ++samples_;
}

BaseEstimate BaseEstimator::estimate(const model::ModelParams& params) const {
  BaseEstimate e;
  e.stiffness_n_m = theta_[0];
  e.damping_n_s_m = theta_[1];
  e.samples = samples_;
  const double H_b = params.total_mass_kg();
  e.valid = samples_ >= kMinSamples && e.stiffness_n_m > 0;
  if (e.stiffness_n_m > 0) {
    e.natural_frequency_hz = std::sqrt(e.stiffness_n_m / H_b) / (2 * M_PI);
    e.damping_ratio = e.damping_n_s_m / (2 * std::sqrt(e.stiffness_n_m * H_b));
  }
  return e;
}

}  // namespace trep::controller
