// The Simbody plant behind the plant seam: the backend's periods are exactly SimbodyPlant's steps.
#include <gtest/gtest.h>

#include "../support/test_model.hpp"
#include "trep/plant_sim/sim_backend.hpp"

using namespace trep;
using plant::Command;
using plant::Status;

namespace {
constexpr double kPeriodS = 1e-3;

plant_sim::PlantOptions options() {
  plant_sim::PlantOptions o;
  o.velocity_servo = test_support::trep_model().velocity_servo;
  return o;
}
}  // namespace

TEST(SimBackend, PeriodsAreSimbodyPlantStepsBitForBit) {
  const model::TrepModel& m = test_support::trep_model();
  plant_sim::SimBackend backend(m.params, options(), m.initial_state, kPeriodS);
  const plant::Capabilities caps = backend.capabilities();
  EXPECT_TRUE(caps.lockstep);
  EXPECT_FALSE(caps.paced_by_device);
  EXPECT_TRUE(caps.torque && caps.velocity);
  ASSERT_EQ(backend.configure(), Status::Ok);
  ASSERT_EQ(backend.activate(), Status::Ok);
  plant_sim::SimbodyPlant reference(m.params, options());
  reference.reset(m.initial_state);

  for (int k = 0; k < 40; ++k) {
    plant::Sample s;
    ASSERT_EQ(backend.read(s), Status::Ok);
    EXPECT_EQ(s.stamp_s, reference.time_s());
    EXPECT_EQ(s.state.q, reference.state().q);
    EXPECT_EQ(s.state.base_x_m, reference.state().base_x_m);
    EXPECT_EQ(s.base_ddx_m_s2, reference.base_acceleration_m_s2()) << "at t_k^-, under the previous command";
    Command c;
    if (k < 20) {
      c.tau_nm = model::Vec3(0.3, -0.1, 0.05);
    } else {
      c.mode = model::CommandMode::Velocity;
      c.dq_ref_rad_s = model::Vec3(0.2, 0.1, -0.3);
    }
    ASSERT_EQ(backend.write(c), Status::Ok);
    ASSERT_EQ(backend.advance(), Status::Ok);
    const model::Vec3 applied =
        k < 20 ? reference.step(c.tau_nm, kPeriodS) : reference.step_velocity(c.dq_ref_rad_s, kPeriodS);
    plant::Sample next;
    ASSERT_EQ(backend.read(next), Status::Ok);
    EXPECT_EQ(next.tau_applied_nm, applied);
  }
  EXPECT_EQ(backend.deactivate(), Status::Ok);
}

TEST(SimBackend, ANonFiniteCommandIsAnErrorStatusNotAnException) {
  const model::TrepModel& m = test_support::trep_model();
  plant_sim::SimBackend backend(m.params, options(), m.initial_state, kPeriodS);
  ASSERT_EQ(backend.configure(), Status::Ok);
  ASSERT_EQ(backend.activate(), Status::Ok);
  Command c;
  c.tau_nm[0] = NAN;
  ASSERT_EQ(backend.write(c), Status::Ok);
  EXPECT_EQ(backend.advance(), Status::Error);
  EXPECT_NE(backend.last_error().find("non-finite"), std::string::npos) << backend.last_error();
}
