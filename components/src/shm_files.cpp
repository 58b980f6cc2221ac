#include "trep/components/shm_files.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace trep {
namespace {

const std::filesystem::path kShmDir = "/dev/shm";

int port_of(const std::string& name, const std::string& prefix) {
  if (name.rfind(prefix, 0) != 0) return -1;
  char* end = nullptr;
  const long port = std::strtol(name.c_str() + prefix.size(), &end, 10);
  return end == name.c_str() + prefix.size() ? -1 : static_cast<int>(port);
}

bool in_domain(int port, int domain) {
  const int first_port = 7400 + 250 * domain;
  return port >= first_port && port < first_port + 250;
}

std::size_t remove_files(const std::vector<std::filesystem::path>& files) {
  std::size_t removed = 0;
  std::error_code ec;
  for (const auto& f : files) removed += std::filesystem::remove(f, ec) ? 1 : 0;
  return removed;
}

// fastrtps_<id> for a participant segment's lock file fastrtps_<id>_el; "" for any other file.
std::string segment_of_lock(const std::string& name) {
  if (name.rfind("fastrtps_", 0) != 0 || name.rfind("fastrtps_port", 0) == 0) return "";
  if (name.size() <= 3 || name.compare(name.size() - 3, 3, "_el") != 0) return "";
  return name.substr(0, name.size() - 3);
}

// Names of the /dev/shm files some process has mapped or open now (/proc/*/maps and /proc/*/fd):
// a participant being created opens an existing port file before it takes the port's lock.
std::set<std::string> shm_files_in_use() {
  std::set<std::string> names;
  std::error_code ec;
  const std::string prefix = kShmDir.string() + "/";
  for (const auto& proc : std::filesystem::directory_iterator("/proc", ec)) {
    const std::string pid = proc.path().filename().string();
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream maps(proc.path() / "maps");
    for (std::string line; std::getline(maps, line);) {
      const auto at = line.find(prefix);
      if (at == std::string::npos) continue;
      std::string name = line.substr(at + prefix.size());
      if (const auto deleted = name.find(" (deleted)"); deleted != std::string::npos) name.erase(deleted);
      names.insert(name);
    }
    std::error_code fd_ec;
    for (const auto& fd : std::filesystem::directory_iterator(proc.path() / "fd", fd_ec)) {
      std::error_code link_ec;
      const std::string target = std::filesystem::read_symlink(fd.path(), link_ec).string();
      if (!link_ec && target.rfind(prefix, 0) == 0) names.insert(target.substr(prefix.size()));
    }
  }
  return names;
}

}  // namespace

bool lock_is_free(const std::string& lock_file) {
  const int fd = open(lock_file.c_str(), O_RDONLY);
  if (fd < 0) return true;
  const bool free = flock(fd, LOCK_EX | LOCK_NB) == 0;
  if (free) flock(fd, LOCK_UN);
  close(fd);
  return free;
}


std::vector<std::string> shm_port_files(int domain) {
  std::vector<std::string> found;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(kShmDir, ec)) {
    const std::string name = entry.path().filename().string();
    for (const std::string prefix : {"fastrtps_port", "sem.fastrtps_port"})
      if (const int port = port_of(name, prefix); port >= 0 && in_domain(port, domain))
        found.push_back(entry.path().string());
  }
  return found;
}

std::set<std::string> shm_segments_of(const std::set<pid_t>& pids) {
  // /proc/locks: "1: FLOCK  ADVISORY  WRITE 1234 00:1a:5678 0 EOF" (waiters carry "->": skipped).
  std::map<ino_t, pid_t> holder_of_inode;
  std::ifstream locks("/proc/locks");
  for (std::string line; std::getline(locks, line);) {
    std::istringstream fields(line);
    std::string id, kind, mode, access, device;
    pid_t pid = 0;
    if (!(fields >> id >> kind >> mode >> access >> pid >> device) || kind != "FLOCK") continue;
    if (pids.count(pid) == 0) continue;
    const auto colon = device.rfind(':');
    if (colon != std::string::npos) holder_of_inode[std::strtoull(device.c_str() + colon + 1, nullptr, 10)] = pid;
  }
  std::set<std::string> segments;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(kShmDir, ec)) {
    const std::string segment = segment_of_lock(entry.path().filename().string());
    if (segment.empty()) continue;
    struct stat st {};
    if (stat(entry.path().c_str(), &st) == 0 && holder_of_inode.count(st.st_ino)) segments.insert(segment);
  }
  return segments;
}

std::size_t remove_dead_segments(const std::set<std::string>& segments) {
  std::vector<std::filesystem::path> dead;
  for (const std::string& segment : segments) {
    const std::filesystem::path lock = kShmDir / (segment + "_el");
    if (!lock_is_free(lock)) continue;
    dead.push_back(kShmDir / segment);
    dead.push_back(lock);
  }
  return remove_files(dead);
}

std::size_t remove_zombie_segments() {
  std::vector<std::string> locked_segments;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(kShmDir, ec))
    if (std::string segment = segment_of_lock(entry.path().filename().string()); !segment.empty())
      locked_segments.push_back(std::move(segment));
  if (locked_segments.empty()) return 0;
  const std::set<std::string> in_use = shm_files_in_use();
  const auto now = std::filesystem::file_time_type::clock::now();
  std::set<std::string> untouched;  // nobody has them open or mapped, and not just made
  for (const std::string& segment : locked_segments) {
    if (in_use.count(segment) != 0 || in_use.count(segment + "_el") != 0) continue;
    const auto written = std::filesystem::last_write_time(kShmDir / (segment + "_el"), ec);
    if (!ec && now - written >= std::chrono::seconds(2)) untouched.insert(segment);
  }
  return remove_dead_segments(untouched);  // of those, the ones whose lock is free
}

std::size_t remove_dead_ports(int domain) {
  std::vector<std::filesystem::path> dead;
  std::error_code ec;
  // A live participant of the domain may still have a dead port mapped, and would go on writing to
  // the unlinked file once a new listener re-creates the port: ports are removed only when no
  // listener of the domain is alive.
  for (const auto& entry : std::filesystem::directory_iterator(kShmDir, ec)) {
    const std::string name = entry.path().filename().string();
    const int port = port_of(name, "fastrtps_port");
    if (port >= 0 && in_domain(port, domain) && name == "fastrtps_port" + std::to_string(port) &&
        !lock_is_free(kShmDir / (name + "_el")))
      return 0;
  }
  // Nor while any process has one of the domain's port files mapped or open (a participant that is
  // starting reuses an existing port file a moment before it locks it).
  const std::set<std::string> in_use = shm_files_in_use();
  for (const std::string& name : in_use) {
    const int port = port_of(name, "fastrtps_port") >= 0 ? port_of(name, "fastrtps_port") : port_of(name, "sem.fastrtps_port");
    if (port >= 0 && in_domain(port, domain)) return 0;
  }
  const auto now = std::filesystem::file_time_type::clock::now();
  for (const auto& entry : std::filesystem::directory_iterator(kShmDir, ec)) {
    const std::string name = entry.path().filename().string();
    const int port = port_of(name, "fastrtps_port");
    if (port < 0 || !in_domain(port, domain) || name != "fastrtps_port" + std::to_string(port)) continue;
    // A port being created exists a moment before its lock is taken: a recent one is left alone.
    // Its semaphore, made with it and not written to after, dates it (the port itself is written).
    const std::filesystem::path semaphore = kShmDir / ("sem." + name + "_mutex");
    const auto created = std::filesystem::exists(semaphore, ec) ? std::filesystem::last_write_time(semaphore, ec)
                                                                 : std::filesystem::last_write_time(entry.path(), ec);
    if (ec || now - created < std::chrono::seconds(1)) continue;
    const std::filesystem::path lock = kShmDir / (name + "_el");
    if (!lock_is_free(lock)) continue;
    dead.push_back(entry.path());
    dead.push_back(lock);
    dead.push_back(semaphore);
  }
  return remove_files(dead);
}

std::vector<std::string> replaced_ports_mapped_here() {
  std::set<std::string> names;
  std::ifstream maps("/proc/self/maps");
  const std::string prefix = kShmDir.string() + "/fastrtps_port", deleted = " (deleted)";
  for (std::string line; std::getline(maps, line);) {
    const std::size_t at = line.find(prefix);
    if (at == std::string::npos || line.size() < deleted.size() ||
        line.compare(line.size() - deleted.size(), deleted.size(), deleted) != 0)
      continue;
    names.insert(line.substr(at + kShmDir.string().size() + 1, line.size() - deleted.size() - at - kShmDir.string().size() - 1));
  }
  return {names.begin(), names.end()};
}

std::string replaced_ports_note() {
  const std::vector<std::string> ports = replaced_ports_mapped_here();
  if (ports.empty()) return "";
  std::string list;
  for (const std::string& p : ports) list += (list.empty() ? "" : ", ") + p;
  return "; this process still maps shared-memory ports that were removed and re-created (" + list +
         "): Fast DDS's port watchdog took a listener for frozen, so what goes through them is lost";
}

}  // namespace trep
