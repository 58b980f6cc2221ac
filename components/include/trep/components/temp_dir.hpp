#pragma once
#include <string>

namespace trep {

// A private temporary folder, removed with everything in it when the object goes away.
class TempDir {
 public:
  // `prefix` names the folder under the system's temporary directory; throws std::runtime_error.
  explicit TempDir(const std::string& prefix = "trep");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

}  // namespace trep
