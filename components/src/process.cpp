#include "trep/components/process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <thread>

namespace trep {

ChildProcess::ChildProcess(std::string name, const std::vector<std::string>& argv, const Env& env,
                           const std::string& stdout_file, const std::string& stderr_file)
    : name_(std::move(name)) {
  if (argv.empty()) throw std::runtime_error(fmt::format("{}: empty command line", name_));
  if (access(argv[0].c_str(), X_OK) != 0)
    throw std::runtime_error(fmt::format("{}: cannot execute {}: {}", name_, argv[0], std::strerror(errno)));
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = getpid();
  pid_ = fork();
  if (pid_ < 0) throw std::runtime_error(fmt::format("{}: fork failed: {}", name_, std::strerror(errno)));
  if (pid_ == 0) {
    setpgid(0, 0);
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(127);  // the parent died before prctl took effect
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    for (const auto& [key, value] : env) setenv(key.c_str(), value.c_str(), 1);
    auto redirect = [](const std::string& file, int target) {
      if (file.empty()) return;
      const int fd = open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) {
        dup2(fd, target);
        close(fd);
      }
    };
    redirect(stdout_file, STDOUT_FILENO);
    // One file for both: one descriptor, so the two streams append to it instead of overwriting each other.
    if (!stderr_file.empty() && stderr_file == stdout_file) {
      dup2(STDOUT_FILENO, STDERR_FILENO);
    } else {
      redirect(stderr_file, STDERR_FILENO);
    }
    // Nothing of the parent's but 0-2: its DDS sockets held open by a child would keep the
    // parent's well-known ports taken after it exits.
    close_range(3, ~0U, 0);
    execv(args[0], args.data());
    std::fprintf(stderr, "%s: exec %s failed: %s\n", name_.c_str(), args[0], std::strerror(errno));
    _exit(127);
  }
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && !status_) stop(std::chrono::milliseconds(2000));
}

std::optional<int> ChildProcess::poll() {
  if (status_ || pid_ <= 0) return status_;
  int raw = 0;
  const pid_t r = waitpid(pid_, &raw, WNOHANG);
  if (r == pid_) status_ = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
  return status_;
}

bool ChildProcess::running() { return !poll().has_value(); }

std::optional<int> ChildProcess::wait_for(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!poll()) {
    if (std::chrono::steady_clock::now() >= deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return status_;
}

void ChildProcess::send_signal(int sig) {
  if (pid_ > 0 && !poll()) kill(pid_, sig);
}

int ChildProcess::stop(std::chrono::milliseconds grace) {
  send_signal(SIGTERM);
  if (auto s = wait_for(grace)) return *s;
  send_signal(SIGKILL);
  while (!poll()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return *status_;
}

std::string ChildProcess::describe(int status) {
  if (status > 128) return fmt::format("killed by signal {} ({})", status - 128, strsignal(status - 128));
  return fmt::format("exit code {}", status);
}

}  // namespace trep
