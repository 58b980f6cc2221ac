#include "capture.hpp"

#include <signal.h>

#include <chrono>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace trep::test_support {

using namespace std::chrono_literals;

LoopbackCapture::LoopbackCapture(const TempDir& dir, int domain)
    : file_(dir.file("domain" + std::to_string(domain) + ".pcapng")), err_file_(dir.file("tshark.err")) {
  const int first_port = 7400 + 250 * domain;
  tshark_ = std::make_unique<ChildProcess>(
      "tshark",
      std::vector<std::string>{"/usr/bin/tshark", "-i", "lo", "-f",
                               "udp portrange " + std::to_string(first_port) + "-" + std::to_string(first_port + 249), "-w",
                               file_, "-q"},
      ChildProcess::Env{}, dir.file("tshark.out"), err_file_);
  for (int i = 0; i < 400; ++i) {
    if (read_file(err_file_).find("Capturing on") != std::string::npos) return;
    if (!tshark_->running()) break;
    std::this_thread::sleep_for(25ms);
  }
  throw std::runtime_error("tshark did not start capturing: " + read_file(err_file_));
}

LoopbackCapture::~LoopbackCapture() {
  if (tshark_ && tshark_->running()) tshark_->stop(2000ms);
}

const std::string& LoopbackCapture::stop() {
  tshark_->send_signal(SIGINT);
  if (!tshark_->wait_for(20s).has_value()) throw std::runtime_error("tshark did not stop within 20 s");
  return file_;
}

std::vector<std::string> tshark_fields(const std::string& capture, const std::string& display_filter,
                                       const std::vector<std::string>& fields) {
  std::vector<std::string> argv = {"/usr/bin/tshark", "-r", capture, "-Y", display_filter, "-T", "fields"};
  for (const std::string& field : fields) argv.insert(argv.end(), {"-e", field});
  const ProgramResult r = run_program(argv, {}, std::chrono::seconds(120));
  if (r.status != 0) throw std::runtime_error("tshark -r " + capture + " failed: " + r.err);
  std::vector<std::string> lines;
  std::istringstream text(r.out);
  for (std::string line; std::getline(text, line);) lines.push_back(line);
  return lines;
}

}  // namespace trep::test_support
