#pragma once
// Child processes for the launcher and the integration tests: started in their own process
// group (Ctrl-C reaches the supervisor only), killed with the parent if it dies.
#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace trep {

class ChildProcess {
 public:
  using Env = std::vector<std::pair<std::string, std::string>>;

  // Starts argv[0] (a path) with the parent's environment plus `env` and no descriptor of the
  // parent's but stdin, stdout and stderr; throws std::runtime_error.
  // Empty output files: the parent's stdout/stderr; the same file for both holds them interleaved.
  ChildProcess(std::string name, const std::vector<std::string>& argv, const Env& env = {},
               const std::string& stdout_file = "", const std::string& stderr_file = "");
  ~ChildProcess();  // stops the child if still running
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  const std::string& name() const { return name_; }
  pid_t pid() const { return pid_; }
  bool running();
  // Exit status once finished: exit code, or 128 + signal number.
  std::optional<int> poll();
  std::optional<int> wait_for(std::chrono::milliseconds timeout);
  void send_signal(int sig);
  // SIGTERM, then SIGKILL after `grace`; returns the exit status.
  int stop(std::chrono::milliseconds grace = std::chrono::milliseconds(3000));
  // Human-readable description of an exit status.
  static std::string describe(int status);

 private:
  std::string name_;
  pid_t pid_ = -1;
  std::optional<int> status_;
};

}  // namespace trep
