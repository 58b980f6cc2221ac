#include "trep/components/shm_files.hpp"

#include <cstdlib>
#include <filesystem>

namespace trep {

std::vector<std::string> shm_port_files(int domain) {
  const int first_port = 7400 + 250 * domain;
  std::vector<std::string> found;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/dev/shm", ec)) {
    const std::string name = entry.path().filename().string();
    for (const std::string prefix : {"fastrtps_port", "sem.fastrtps_port"}) {
      if (name.rfind(prefix, 0) != 0) continue;
      const int port = std::atoi(name.c_str() + prefix.size());
      if (port >= first_port && port < first_port + 250) found.push_back(entry.path().string());
    }
  }
  return found;
}

}  // namespace trep
