#include <gtest/gtest.h>

#include <fstream>

#include "trep/components/config.hpp"
#include "trep/components/temp_dir.hpp"
#include "trep/controller/friction_model.hpp"

using namespace trep;

TEST(FrictionModel, WrittenFileReadsBackExactly) {
  const TempDir dir("test_friction");
  const model::Vec3 d(0.05, 1.0 / 3.0, 0.0500000000000001);
  std::ofstream(dir.file("f.yaml")) << controller::friction_model_yaml(d, "from a test");
  const controller::FrictionModel m = controller::load_friction_model(dir.file("f.yaml"));
  EXPECT_TRUE(m.valid);
  EXPECT_EQ(m.viscous_n_m_s_rad, d);
}

TEST(FrictionModel, NegativeCoefficientNamesTheKey) {
  const TempDir dir("test_friction");
  std::ofstream(dir.file("f.yaml")) << controller::friction_model_yaml(model::Vec3(0.05, -0.01, 0.05), "bad");
  try {
    controller::load_friction_model(dir.file("f.yaml"));
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("viscous_n_m_s_rad[1]: must be in [0, 10], got -0.01"), std::string::npos) << e.what();
  }
}
