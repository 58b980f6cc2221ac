#pragma once
// The shared-memory files a Fast DDS domain leaves in /dev/shm: what tests and benchmarks check
// for leftovers (a killed participant's port files stop later ones of its domain discovering).
#include <string>
#include <vector>

namespace trep {

// Paths of the SHM port files of `domain` (ports 7400 + 250 d ... + 249) and their semaphores.
std::vector<std::string> shm_port_files(int domain);

}  // namespace trep
