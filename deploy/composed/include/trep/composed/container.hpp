#pragma once
// A composed deployment's container (trep_composed): the graph's components (trajectory,
// controller, simulated plant, optionally the logger) as threads of one process, each with its own
// participant named as its process would be, over the same topics; Fast DDS delivers between
// them intra-process, in the writer's thread. This header holds the container's pure logic: how
// the components' ends make the container's exit.
#include <string>
#include <vector>

namespace trep::composed {

// The components a container runs, as its subcommands, in start order; `run_ender` ends the run.
struct ComponentKind {
  const char* key;          // the subcommand
  const char* participant;  // its participant (and lifecycle) name, as the process's
  bool required;
  bool stops_last;          // the logger: stopped once every other component has ended
};
inline constexpr ComponentKind kComponents[] = {{"logger", "trep_logger", false, true},
                                                {"trajectory", "trep_trajectory", true, false},
                                                {"controller", "trep_controller", true, false},
                                                {"plant_sim", "trep_plant_sim", true, false}};
inline constexpr const char* kRunEnder = "plant_sim";

// How one component's thread ended, in the order they ended.
struct ComponentEnd {
  std::string key;
  int code = 0;
  std::string error;         // the exception that ended it ("" none)
  bool before_stop = false;  // ended before the container asked it to stop
};

struct Outcome {
  int code = 0;
  std::string message;  // "" when the run went well; else one line naming the component
};

// The first component that failed decides: an error (its message, exit 2), a non-zero exit (the
// plant's 3: a fault or a safe stop), or a component other than the plant that ended on its own
// before the run did (exit 1). Otherwise 0.
Outcome container_outcome(const std::vector<ComponentEnd>& ends);

}  // namespace trep::composed
