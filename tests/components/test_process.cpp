#include <gtest/gtest.h>
#include <fcntl.h>
#include <unistd.h>

#include <string>

#include "trep/components/process.hpp"

namespace {

// A descriptor the parent opened without close-on-exec (as Fast DDS's sockets are) does not reach the child.
TEST(ChildProcess, InheritsNoDescriptorOfTheParentButTheStandardThree) {
  const int fd = open("/dev/null", O_RDONLY);  // no O_CLOEXEC
  ASSERT_GE(fd, 3);
  const std::string probe = "test ! -e /proc/self/fd/" + std::to_string(fd) + " && test -e /proc/self/fd/2";
  trep::ChildProcess child("probe", {"/bin/sh", "-c", probe});
  EXPECT_EQ(child.wait_for(std::chrono::seconds(10)), 0) << "descriptor " << fd << " reached the child";
  close(fd);
}

}  // namespace
