#include "machine_floor.hpp"

#include <signal.h>

#include <filesystem>
#include <regex>

#include "programs.hpp"

namespace trep::test_support {

MachineFloor::MachineFloor(const TempDir& dir) : out_(dir.file("cyclictest.out")) {
  if (!std::filesystem::exists("/usr/bin/cyclictest")) return;
  child_ = std::make_unique<ChildProcess>(
      "cyclictest", std::vector<std::string>{"/usr/bin/cyclictest", "-q", "-m", "-p", "90", "-i", "1000"},
      ChildProcess::Env{}, out_, out_);
}

MachineFloor::~MachineFloor() { stop_max_us(); }

std::optional<long> MachineFloor::stop_max_us() {
  if (!child_) return max_us_;
  child_->send_signal(SIGINT);  // it prints its summary and exits
  child_->wait_for(std::chrono::seconds(5));
  child_.reset();
  std::smatch max;
  const std::string text = read_file(out_);
  if (std::regex_search(text, max, std::regex(R"(Max:\s+(\d+))"))) max_us_ = std::stol(max[1]);
  return max_us_;
}

std::string MachineFloor::stalled() {
  const std::optional<long> max_us = stop_max_us();
  if (!max_us || *max_us < kStallUs) return "";
  return "the machine stalled " + std::to_string(*max_us) + " us itself during the run (cyclictest)";
}

}  // namespace trep::test_support
