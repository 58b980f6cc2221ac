#pragma once
// Online estimate of the flexible base's stiffness and damping, hence its natural frequency and
// damping ratio, by recursive least squares on the base row of the EOM (paper (1)):
//   -(H_b x_b'' + H_bm q'' + c_b(q, q')) = K_b x_b + D_b x_b'
// The masses are the model's; x_b, x_b', x_b'', q, q', q'' are measured. With the arm locked the
// base would ring at sqrt(K_b / H_b) with damping ratio D_b / (2 sqrt(K_b H_b)).
// Pure, allocation-free; real-time safe.
#include "trep/model/model.hpp"

namespace trep::controller {

struct BaseEstimate {
  double stiffness_n_m = 0;
  double damping_n_s_m = 0;
  double natural_frequency_hz = 0;  // sqrt(K_b / H_b) / 2 pi
  double damping_ratio = 0;         // D_b / (2 sqrt(K_b H_b))
  long samples = 0;                 // periods with enough base motion to learn from
  bool valid = false;               // enough samples and a positive stiffness
};

class BaseEstimator {
 public:
  // forgetting: RLS forgetting factor in (0, 1] (1: plain least squares over the whole run).
  explicit BaseEstimator(double forgetting = 1.0);
  void reset();
  // One period: state at t_k, joint and base accelerations at t_k^-.
  void update(const model::ModelParams& params, const model::RobotState& state, const model::Vec3& ddq,
              double base_ddx_m_s2);
  BaseEstimate estimate(const model::ModelParams& params) const;

 private:
  double forgetting_;
  Eigen::Vector2d theta_;     // [K_b, D_b]
  Eigen::Matrix2d P_;
  long samples_ = 0;
};

}  // namespace trep::controller
