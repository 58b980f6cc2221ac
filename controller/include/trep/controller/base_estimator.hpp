#pragma once
// Online estimate of the flexible base's stiffness and damping, hence its natural frequency and
// damping ratio. The base row of the EOM (paper (1)) is the system's momentum balance along X:
//   H_b x_b'' + H_bm q'' + c_b = d/dt (H_b x_b' + H_bm q') = M x_CoM'' = -K_b x_b - D_b x_b'
// with M = H_b the total mass and x_CoM the system's centre of mass (model::com_position). So the
// estimate needs positions only: x_CoM from q and x_b, and x_b. Both go through one 4th-order
// Butterworth low-pass F (noise), then central differences give M (F x_CoM)'' and (F x_b)' at the
// same instant as F x_b; recursive least squares fits
//   -M (F x_CoM)'' = K_b (F x_b) + D_b (F x_b)' + c
// (c absorbs a constant error in the gauge's zero). Every regressor has F's delay, so none is
// biased against another, and the rates and accelerations a state carries (estimates with their
// own delays on the robot, hw_bridge's StateEstimator) are not used. With the arm locked the base
// would ring at sqrt(K_b / H_b) with damping ratio D_b / (2 sqrt(K_b H_b)).
// Allocation-free; real-time safe.
#include <array>
#include <cstdint>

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

struct BaseEstimatorOptions {
  double forgetting = 1.0;   // RLS forgetting factor in (0, 1] (1: plain least squares over the whole run)
  double period_s = 0.001;   // between updates: the control period
  double filter_hz = 10.0;   // corner of the common low-pass F, above the base mode (3 Hz), below Nyquist / 10
};

class BaseEstimator {
 public:
  explicit BaseEstimator(double forgetting = 1.0);
  // Throws std::invalid_argument on options outside their ranges.
  explicit BaseEstimator(const BaseEstimatorOptions& options);
  void reset();
  // One period: the state at t_k. Only its positions (q, x_b) are used; ddq and base_ddx are
  // kept for the callers and ignored. `seq` (0: not known) is the state's period index: up to 20
  // lost periods are filled in by straight lines; a longer gap, a seq going back or a non-finite
  // position restarts the filters (what was learnt is kept).
  void update(const model::ModelParams& params, const model::RobotState& state, const model::Vec3& ddq,
              double base_ddx_m_s2, std::uint64_t seq = 0);
  BaseEstimate estimate(const model::ModelParams& params) const;
  // Periods from a (re)start of the filters before their output is used.
  int settle_periods() const { return settle_periods_; }

 private:
  // One second-order section, transposed direct form II.
  struct Biquad {
    double b0 = 1, b1 = 0, b2 = 0, a1 = 0, a2 = 0;
    double s1 = 0, s2 = 0;
    void rest_at(double x);  // the state of a constant input x held forever
    double step(double x);
  };
  struct LowPass {
    std::array<Biquad, 2> sections;
    std::array<double, 3> out{};  // the newest three outputs, newest first
    void rest_at(double x);
    void step(double x);
  };
  void restart(double com_x_m, double base_x_m);

  BaseEstimatorOptions options_;
  int settle_periods_ = 0;
  LowPass com_filter_, base_filter_;
  double last_com_x_m_ = 0, last_base_x_m_ = 0;  // the previous sample, for filling a gap
  double com_origin_m_ = 0;  // x_CoM at the restart, subtracted: only its second difference is used
  int since_restart_ = -1;                       // -1: no sample yet
  std::uint64_t last_seq_ = 0;
  Eigen::Vector3d theta_;  // [K_b, D_b, c]
  Eigen::Matrix3d P_;
  long samples_ = 0;
};

}  // namespace trep::controller
