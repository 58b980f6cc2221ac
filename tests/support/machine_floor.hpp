// The machine's own real-time floor beside a real-time test: cyclictest (rt-tests) at SCHED_FIFO
// 90, above the graph's priorities. A run that misses its real-time bounds while the machine
// itself stalled kStallUs or more says so and skips; one that misses them on a machine that held
// real time still fails.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "trep/components/process.hpp"
#include "trep/components/temp_dir.hpp"

namespace trep::test_support {

class MachineFloor {
 public:
  // Longer than the watchdogs' 10 periods at 1 kHz with margin: no 1 kHz graph holds its bounds through it.
  static constexpr long kStallUs = 8000;
  // Starts cyclictest (nothing without /usr/bin/cyclictest); its output goes into `dir`.
  explicit MachineFloor(const TempDir& dir);
  ~MachineFloor();
  // Stops it (it prints its summary) and returns its longest wake-up delay in µs; nullopt
  // without cyclictest or a summary. Once; later calls return the same.
  std::optional<long> stop_max_us();
  // Stops it; "" when the machine held real time (or was not measured), else why a missed bound is
  // the machine's: "the machine stalled N us itself during the run (cyclictest)".
  std::string stalled();

 private:
  std::string out_;
  std::unique_ptr<ChildProcess> child_;
  std::optional<long> max_us_;
};

}  // namespace trep::test_support
