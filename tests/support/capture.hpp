#pragma once
// A packet capture of one DDS domain's UDP ports on loopback (tshark, Debian's Wireshark CLI),
// and tshark's fields of what it caught.
#include <memory>
#include <string>
#include <vector>

#include "programs.hpp"

namespace trep::test_support {

class LoopbackCapture {
 public:
  // Starts tshark on `domain`'s ports (the domain's 250 ports from 7400 + 250 * domain) and waits
  // until it captures; throws std::runtime_error with tshark's words if it does not.
  LoopbackCapture(const TempDir& dir, int domain);
  ~LoopbackCapture();  // stops tshark if still running
  // Stops the capture and returns the file, once tshark has written it.
  const std::string& stop();

 private:
  std::string file_;
  std::string err_file_;
  std::unique_ptr<ChildProcess> tshark_;
};

// Per packet of `capture` that `display_filter` keeps, its `fields` tab-separated (tshark -T fields;
// a field repeated in a packet joins its values with ',').
std::vector<std::string> tshark_fields(const std::string& capture, const std::string& display_filter,
                                       const std::vector<std::string>& fields);

}  // namespace trep::test_support
