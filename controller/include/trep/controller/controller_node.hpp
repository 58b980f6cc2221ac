#pragma once
// The controller process: for every PlantState it evaluates the trajectory plan at the plant's
// stamp minus the plan's origin, runs the law and answers with a JointCommand (same seq) and ControllerDiagnostics.
// Inputs: trep/plant/state, trep/trajectory. Outputs: trep/controller/command, .../diagnostics.
#include <memory>
#include <string>
#include <vector>
#include <string>

#include "trep/components/dds.hpp"
#include "trep/components/topics.hpp"
#include "trep/controller/base_estimator.hpp"
#include "trep/controller/laws.hpp"
#include "trep/model/model.hpp"

namespace trep::controller {

struct ControllerNodeOptions {
  Law law = Law::Pivs;
  LawParams params;
  BaseEstimatorOptions base_estimator;  // period_s: the model's control period
  // Readers that must have matched before the first answer (e.g. the logger), so none misses it.
  int command_readers = 1;
  int diagnostics_readers = 0;
  int estimate_readers = 0;
  // The graph's processes whose readers of the command, diagnostics and estimate (per the topic
  // catalog) must match before the first answer (--peers; the supervisor passes its process table).
  std::vector<std::string> peers;
  double start_timeout_s = 30;
  topics::LoopTransport loop_transport = topics::LoopTransport::Reliable;  // of the state reader
};

class ControllerNode {
 public:
  ControllerNode(const model::ModelParams& params, const ControllerNodeOptions& options, const dds::DdsOptions& dds);
  ~ControllerNode();
  // Serves until shutdown is requested; returns the exit code.
  int run();

 private:
  int run_answering();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trep::controller
