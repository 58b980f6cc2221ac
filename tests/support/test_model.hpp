#pragma once
// The project's model file, loaded once per test program.
#include "trep/model/model.hpp"

namespace trep::test_support {
inline const model::TrepModel& trep_model() {
  static const model::TrepModel m = model::load_model(TREP_MODEL_FILE);
  return m;
}
}  // namespace trep::test_support
