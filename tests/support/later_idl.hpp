#pragma once
// trep::PlantState as a later version of idl/trep.idl might define it: a member inserted, two
// swapped, a string at the end. A sample of it read as this build's type is misread.
namespace trep::test_support {

inline constexpr const char* kLaterPlantStateIdl = R"(
module trep {
  enum PlantSource { PLANT_SIMULATED, PLANT_HARDWARE };
  struct PlantState {
    double stamp_s;
    unsigned long long seq;
    double base_offset_m;
    double q[3];
    double dq[3];
    double base_x_m;
    double base_dx_m_s;
    double base_ddx_m_s2;
    double ddq[3];
    double tau_applied[3];
    boolean torque_limited;
    unsigned long long late_commands;
    PlantSource source;
    boolean safe_stop;
    string note;
  };
};
)";

}  // namespace trep::test_support
