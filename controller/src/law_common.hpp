#pragma once
// Pieces every law shares (private to the controller library): input checks, the per-cycle
// kinematics/dynamics with the singularity-guarded J+, and the output limits. Real-time safe.
#include "trep/controller/laws.hpp"

namespace trep::controller::detail {

bool finite(const model::RobotState& s);
bool finite(const TaskReference& r);

// What every law computes first from the state.
struct Frame {
  model::TipKinematics kin;
  model::Dynamics dyn;
  model::Mat32 J_pinv = model::Mat32::Zero();  // J+, regularized below kSingularGuardSigma_m
  Eigen::Matrix2d JJt = Eigen::Matrix2d::Zero();
};

// Fills frame and the state part of diag (x, v, tip error, det(J J^T), sigma_min, det J_vs, n_bd,
// |H_bm q'|, singular_guard). Inputs must be finite.
void prepare(const model::ModelParams& params, const model::RobotState& state, const TaskReference& ref, Frame& frame,
             LawDiagnostics& diag);

// sigma_min(J) from J J^T (2x2, symmetric).
double sigma_min(const Eigen::Matrix2d& JJt);

// J^T (J J^T + lambda^2 I)^-1.
model::Mat32 damped_pinv(const model::Mat23& J, const Eigen::Matrix2d& JJt, double lambda2);

// Nakamura-Hanafusa schedule: lambda^2 = lambda_max^2 (1 - (sigma / threshold)^2) below threshold, else 0.
double scheduled_damping2(double sigma, double threshold, double lambda_max);

// Non-finite tau: model::safe_stop_torque and nonfinite_guard; else clip at the limits (torque_saturated).
void limit_torque(const model::ModelParams& params, const model::RobotState& state, const Vec3& tau, const Vec3& qdd,
                  TorqueCommand& command, LawDiagnostics& diag);

// Non-finite rate: zero and nonfinite_guard; else scale down uniformly to the limits (rate_saturated).
void limit_rate(const model::ModelParams& params, const Vec3& dq, RateCommand& command, LawDiagnostics& diag);

}  // namespace trep::controller::detail
