// remove_zombie_segments takes only segments whose owner is gone, never one being created.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>

#include "trep/components/shm_files.hpp"

namespace {

// A segment and its lock, as Fast DDS names them, written `age` ago.
struct FakeSegment {
  std::string path;
  FakeSegment(const std::string& tag, std::chrono::seconds age)
      : path("/dev/shm/fastrtps_ztest" + std::to_string(getpid()) + tag) {
    for (const std::string& file : {path, path + "_el"}) {
      std::ofstream(file) << "x";
      std::filesystem::last_write_time(file, std::filesystem::file_time_type::clock::now() - age);
    }
  }
  ~FakeSegment() {
    std::error_code ec;
    std::filesystem::remove(path, ec);
    std::filesystem::remove(path + "_el", ec);
  }
  bool exists() const { return std::filesystem::exists(path) && std::filesystem::exists(path + "_el"); }
};

}  // namespace

TEST(ShmFiles, RemovesASegmentWhoseOwnerIsGone) {
  const FakeSegment zombie("a", std::chrono::seconds(10));
  // Gone afterwards, whoever removed it: a launcher of a test running beside this one sweeps the
  // zombies of /dev/shm at its start too (a CI run's count came out 0, the files gone).
  trep::remove_zombie_segments();
  EXPECT_FALSE(std::filesystem::exists(zombie.path));
  EXPECT_FALSE(std::filesystem::exists(zombie.path + "_el"));
}

TEST(ShmFiles, KeepsALockedSegmentAnOpenOneAndAFreshOne) {
  const FakeSegment locked("b", std::chrono::seconds(10));
  const FakeSegment open("c", std::chrono::seconds(10));
  const FakeSegment fresh("d", std::chrono::seconds(0));
  // A child holds the lock (flock), as a live participant does; this process holds `open` open only,
  // as a participant between creating its lock file and locking it.
  const int open_fd = ::open((open.path + "_el").c_str(), O_RDONLY);
  ASSERT_GE(open_fd, 0);
  int ready[2];
  ASSERT_EQ(pipe(ready), 0);
  const pid_t holder = fork();
  ASSERT_GE(holder, 0);
  if (holder == 0) {
    close(open_fd);
    const int fd = ::open((locked.path + "_el").c_str(), O_RDONLY);
    const bool ok = fd >= 0 && flock(fd, LOCK_EX) == 0;
    (void)!write(ready[1], ok ? "1" : "0", 1);
    pause();
    _exit(0);
  }
  char ok = '0';
  ASSERT_EQ(read(ready[0], &ok, 1), 1);
  ASSERT_EQ(ok, '1');
  trep::remove_zombie_segments();
  kill(holder, SIGKILL);
  waitpid(holder, nullptr, 0);
  close(open_fd);
  close(ready[0]);
  close(ready[1]);
  EXPECT_TRUE(locked.exists());
  EXPECT_TRUE(open.exists());
  EXPECT_TRUE(fresh.exists());
}

// A port Fast DDS replaced (its file removed while this process maps it) is named; until then not.
TEST(ShmFiles, NamesAPortThatWasReplacedUnderItsMapping) {
  const std::string name = "fastrtps_port_ztest" + std::to_string(getpid());
  const std::string path = "/dev/shm/" + name;
  const int fd = open(path.c_str(), O_CREAT | O_RDWR, 0600);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(ftruncate(fd, 4096), 0);
  void* mapped = mmap(nullptr, 4096, PROT_READ, MAP_SHARED, fd, 0);
  close(fd);
  ASSERT_NE(mapped, MAP_FAILED);
  const std::vector<std::string> in_place = trep::replaced_ports_mapped_here();
  EXPECT_EQ(std::count(in_place.begin(), in_place.end(), name), 0) << "a port still in place is not replaced";
  EXPECT_EQ(trep::replaced_ports_note(), "");
  ASSERT_EQ(unlink(path.c_str()), 0);
  const std::vector<std::string> replaced = trep::replaced_ports_mapped_here();
  EXPECT_EQ(std::count(replaced.begin(), replaced.end(), name), 1);
  EXPECT_NE(trep::replaced_ports_note().find(name), std::string::npos);
  munmap(mapped, 4096);
  EXPECT_EQ(trep::replaced_ports_note(), "");
}
