#pragma once
// YAML configuration with errors that name the file and the full key ("base.stiffness_n_m").
#include <yaml-cpp/yaml.h>

#include <array>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <vector>

namespace trep::config {

// Bad configuration; what() is one line naming the file and key.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr std::size_t kMaxFileBytes = 1 << 20;
inline constexpr std::size_t kMaxNodes = 100000;

class Node {
 public:
  // Throws ConfigError when the file is missing, not valid YAML, not a mapping at the top, larger
  // than kMaxFileBytes or kMaxNodes (aliases counted at each use: a "billion laughs" file), or
  // holds a key twice in one mapping (yaml-cpp would silently read the first).
  static Node load_file(const std::string& path);
  static Node from_string(const std::string& text, const std::string& origin);

  // Required child; throws ConfigError naming the key when absent.
  Node operator[](const std::string& key) const;
  Node at(std::size_t index) const;
  bool has(const std::string& key) const;
  std::size_t size() const;
  bool is_map() const { return node_.IsMap(); }
  bool is_sequence() const { return node_.IsSequence(); }
  std::vector<std::string> keys() const;
  // Rejects keys outside `allowed` (catches typos that would otherwise be silently ignored) and
  // keys given twice ("origin: key: duplicate key"; yaml-cpp would silently read the first).
  void expect_only(std::initializer_list<const char*> allowed) const;

  double as_double() const;  // finite
  double as_positive() const;  // finite and > 0
  double as_nonnegative() const;  // finite and >= 0
  // Finite and in [min, max] (in (0, max] for as_positive_up_to); else "must be in [min, max], got v".
  double as_in(double min, double max) const;
  double as_positive_up_to(double max) const;
  long as_int_in(long min, long max) const;
  // Each entry in [min, max]; the entry's index is in the message.
  template <std::size_t N>
  std::array<double, N> as_array_in(double min, double max) const {
    std::array<double, N> a = as_array<N>();
    for (std::size_t i = 0; i < N; ++i) a[i] = at(i).as_in(min, max);
    return a;
  }
  long as_int() const;
  bool as_bool() const;
  std::string as_string() const;
  // One of `choices`; otherwise "expected a, b or c, got 'x'".
  std::string as_choice(std::initializer_list<const char*> choices) const;
  std::vector<double> as_doubles(std::size_t expected_size) const;  // each finite
  template <std::size_t N>
  std::array<double, N> as_array() const {
    const std::vector<double> v = as_doubles(N);
    std::array<double, N> a{};
    for (std::size_t i = 0; i < N; ++i) a[i] = v[i];
    return a;
  }

  double get_double(const std::string& key, double fallback) const;
  long get_int(const std::string& key, long fallback) const;
  bool get_bool(const std::string& key, bool fallback) const;
  std::string get_string(const std::string& key, const std::string& fallback) const;

  const std::string& key_path() const { return path_; }
  const std::string& origin() const { return origin_; }
  // ConfigError "origin: key: message".
  [[noreturn]] void fail(const std::string& message) const;

 private:
  Node(YAML::Node node, std::string origin, std::string path)
      : node_(std::move(node)), origin_(std::move(origin)), path_(std::move(path)) {}
  std::string scalar_text() const;

  YAML::Node node_;
  std::string origin_;
  std::string path_;
};

}  // namespace trep::config
