#include "trep/controller/base_estimator.hpp"

#include <cmath>

namespace trep::controller {
namespace {
// Below this the base hardly moves: its row carries mostly rounding, not K_b and D_b.
constexpr double kMinDeflection_m = 1e-6;
constexpr double kMinRate_m_s = 1e-5;
constexpr long kMinSamples = 200;
// Initial covariance: a prior so weak that a few samples override it.
constexpr double kInitialCovariance = 1e12;
}  // namespace

BaseEstimator::BaseEstimator(double forgetting) : forgetting_(forgetting) { reset(); }

void BaseEstimator::reset() {
  theta_.setZero();
  P_ = Eigen::Matrix2d::Identity() * kInitialCovariance;
  samples_ = 0;
}

void BaseEstimator::update(const model::ModelParams& params, const model::RobotState& s, const model::Vec3& ddq,
                           double base_ddx_m_s2) {
  if (!(std::isfinite(s.base_x_m) && std::isfinite(s.base_dx_m_s) && std::isfinite(base_ddx_m_s2) && ddq.allFinite() &&
        s.q.allFinite() && s.dq.allFinite()))
    return;
  if (std::abs(s.base_x_m) < kMinDeflection_m && std::abs(s.base_dx_m_s) < kMinRate_m_s) return;
  model::Dynamics d;
  model::compute_dynamics(params, s.q, s.dq, d);
  const double y = -(d.H_b * base_ddx_m_s2 + d.H_bm.dot(ddq.transpose()) + d.c_b);
  const Eigen::Vector2d phi(s.base_x_m, s.base_dx_m_s);
  const Eigen::Vector2d P_phi = P_ * phi;
  const Eigen::Vector2d gain = P_phi / (forgetting_ + phi.dot(P_phi));
  theta_ += gain * (y - phi.dot(theta_));
  P_ = (P_ - gain * P_phi.transpose()) / forgetting_;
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
