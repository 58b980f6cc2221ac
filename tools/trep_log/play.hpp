#pragma once
// trep-log play: a recorded log published again onto a domain with its original timing (like
// `ros2 bag play`), e.g. to drive trep-topic or a viewer without a robot.
#include <string>
#include <vector>

#include "trep/components/dds.hpp"

namespace trep::log_tool {

struct PlayOptions {
  std::string file;
  double rate = 1.0;                 // playback speed: 2 plays twice as fast
  std::vector<std::string> topics;   // empty: every topic of the log
  dds::DdsOptions dds;               // its graph is the partition the samples go to
  bool force = false;                // topics that move the robot into a graph other than the replay one
  double wait_for_readers_s = 2.0;   // before the first sample: until every topic has a reader, at most this long
};

// The graph a replay goes to unless told otherwise: no live graph reads it by accident.
inline constexpr const char* kReplayGraph = "replay";

// Plays the log; returns 0 when every message was written, 130 on Ctrl-C. Throws
// std::invalid_argument (bad options, a topic not in the log, a refused topic) or McapError.
int play(const PlayOptions& options);

}  // namespace trep::log_tool
