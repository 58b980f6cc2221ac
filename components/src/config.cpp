#include "trep/components/config.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>

namespace trep::config {
namespace {

// Keys and values end up in one-line messages: control characters are shown escaped.
std::string printable(const std::string& text) {
  std::string out;
  for (unsigned char c : text) out += c < 0x20 || c == 0x7f ? fmt::format("\\x{:02x}", c) : std::string(1, char(c));
  return out;
}

// Walks the whole document once: duplicate keys anywhere, and a bound on the nodes visited, so
// that aliases nested into an exponential tree fail here instead of in whoever walks it next.
void check_document(const YAML::Node& node, const std::string& origin, const std::string& path, std::size_t& visited) {
  if (++visited > kMaxNodes)
    throw ConfigError(fmt::format("{}: more than {} values (aliases counted at each use): not a configuration file",
                                  origin, kMaxNodes));
  if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) check_document(node[i], origin, fmt::format("{}[{}]", path, i), visited);
  } else if (node.IsMap()) {
    std::vector<std::string> seen;
    for (const auto& kv : node) {
      if (!kv.first.IsScalar()) throw ConfigError(fmt::format("{}: {}: a key must be a plain value", origin,
                                                              path.empty() ? "(top level)" : path));
      const std::string key = printable(kv.first.Scalar());
      const std::string child = path.empty() ? key : path + "." + key;
      if (std::find(seen.begin(), seen.end(), key) != seen.end())
        throw ConfigError(fmt::format("{}: {}: duplicate key", origin, child));
      seen.push_back(key);
      check_document(kv.second, origin, child, visited);
    }
  }
}

void check_root(const YAML::Node& root, const std::string& origin) {
  if (!root.IsMap())
    throw ConfigError(fmt::format("{}: (top level): expected a mapping of keys, got {}", origin,
                                  root.IsNull() ? "an empty document" : "a single value or a list"));
  std::size_t visited = 0;
  check_document(root, origin, "", visited);
}

}  // namespace

Node Node::load_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(fmt::format("{}: cannot open configuration file", path));
  std::string text;
  text.resize(kMaxFileBytes + 1);
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<std::size_t>(in.gcount()));
  if (text.size() > kMaxFileBytes)
    throw ConfigError(fmt::format("{}: larger than {} bytes: not a configuration file", path, kMaxFileBytes));
  return from_string(text, path);
}

Node Node::from_string(const std::string& text, const std::string& origin) {
  if (text.find('\0') != std::string::npos)
    throw ConfigError(fmt::format("{}: holds NUL bytes: not a YAML text file", origin));
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(fmt::format("{}: line {}: invalid YAML: {}", origin, e.mark.line + 1, printable(e.msg)));
  }
  check_root(root, origin);
  return Node(root, origin, "");
}

void Node::fail(const std::string& message) const {
  throw ConfigError(
      fmt::format("{}: {}: {}", origin_, path_.empty() ? "(top level)" : printable(path_), printable(message)));
}

Node Node::operator[](const std::string& key) const {
  const std::string child_path = path_.empty() ? key : path_ + "." + key;
  if (!node_.IsMap()) fail(fmt::format("expected a mapping holding '{}'", key));
  YAML::Node child = node_[key];
  if (!child.IsDefined() || child.IsNull())
    throw ConfigError(fmt::format("{}: {}: missing key", origin_, child_path));
  return Node(child, origin_, child_path);
}

Node Node::at(std::size_t index) const {
  if (!node_.IsSequence()) fail("expected a list");
  if (index >= node_.size()) fail(fmt::format("has {} entries, entry {} needed", node_.size(), index));
  return Node(node_[index], origin_, fmt::format("{}[{}]", path_, index));
}

bool Node::has(const std::string& key) const {
  if (!node_.IsMap()) return false;
  const YAML::Node child = node_[key];
  return child.IsDefined() && !child.IsNull();
}

std::size_t Node::size() const {
  if (!node_.IsSequence() && !node_.IsMap()) fail("expected a list");
  return node_.size();
}

std::vector<std::string> Node::keys() const {
  if (!node_.IsMap()) fail("expected a mapping");
  std::vector<std::string> out;
  for (const auto& kv : node_) out.push_back(kv.first.as<std::string>());
  return out;
}

void Node::expect_only(std::initializer_list<const char*> allowed) const {
  const std::vector<std::string> all = keys();
  for (auto it = all.begin(); it != all.end(); ++it) {
    const std::string child_path = path_.empty() ? *it : path_ + "." + *it;
    // yaml-cpp keeps both entries of a repeated key and reads the first: the second would be ignored.
    if (std::find(all.begin(), it, *it) != it)
      throw ConfigError(fmt::format("{}: {}: duplicate key", origin_, child_path));
    const bool known = std::any_of(allowed.begin(), allowed.end(), [&](const char* a) { return *it == a; });
    if (!known) {
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      throw ConfigError(fmt::format("{}: {}: unknown key (expected one of: {})", origin_, child_path, list));
    }
  }
}

std::string Node::scalar_text() const {
  if (!node_.IsScalar()) fail("expected a scalar value");
  return node_.Scalar();
}

double Node::as_double() const {
  const std::string text = scalar_text();
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(begin, &end);
  // YAML spells infinities and NaN its own way; reject them as well as strtod's forms.
  const bool yaml_special = text == ".nan" || text == ".NaN" || text == ".inf" || text == "-.inf" ||
                            text == ".Inf" || text == "-.Inf" || text == "+.inf";
  if (end == begin || *end != '\0' || errno == ERANGE || yaml_special || !std::isfinite(value))
    fail(fmt::format("expected a finite number, got '{}'", text));
  return value;
}

double Node::as_positive() const {
  const double v = as_double();
  if (!(v > 0.0)) fail(fmt::format("must be > 0, got {}", v));
  return v;
}

double Node::as_nonnegative() const {
  const double v = as_double();
  if (v < 0.0) fail(fmt::format("must be >= 0, got {}", v));
  return v;
}

double Node::as_in(double min, double max) const {
  const double v = as_double();
  if (v < min || v > max) fail(fmt::format("must be in [{}, {}], got {}", min, max, v));
  return v;
}

double Node::as_positive_up_to(double max) const {
  const double v = as_double();
  if (!(v > 0.0) || v > max) fail(fmt::format("must be in (0, {}], got {}", max, v));
  return v;
}

long Node::as_int_in(long min, long max) const {
  const long v = as_int();
  if (v < min || v > max) fail(fmt::format("must be an integer in [{}, {}], got {}", min, max, v));
  return v;
}

long Node::as_int() const {
  const std::string text = scalar_text();
  char* end = nullptr;
  errno = 0;
  const long value = std::strtol(text.c_str(), &end, 10);
  if (end == text.c_str() || *end != '\0' || errno == ERANGE)
    fail(fmt::format("expected an integer, got '{}'", text));
  return value;
}

bool Node::as_bool() const {
  const std::string text = scalar_text();
  if (text == "true" || text == "True" || text == "yes" || text == "on") return true;
  if (text == "false" || text == "False" || text == "no" || text == "off") return false;
  fail(fmt::format("expected true or false, got '{}'", text));
}

std::string Node::as_string() const { return scalar_text(); }

std::string Node::as_choice(std::initializer_list<const char*> choices) const {
  const std::string value = as_string();
  if (std::any_of(choices.begin(), choices.end(), [&](const char* c) { return value == c; })) return value;
  std::string list;
  std::size_t i = 0;
  for (const char* c : choices) {
    if (i > 0) list += i + 1 == choices.size() ? " or " : ", ";
    list += c;
    ++i;
  }
  fail(fmt::format("expected {}, got '{}'", list, value));
}

std::vector<double> Node::as_doubles(std::size_t expected_size) const {
  if (!node_.IsSequence()) fail(fmt::format("expected a list of {} numbers", expected_size));
  if (node_.size() != expected_size)
    fail(fmt::format("expected {} numbers, got {}", expected_size, node_.size()));
  std::vector<double> out;
  out.reserve(expected_size);
  for (std::size_t i = 0; i < expected_size; ++i) out.push_back(at(i).as_double());
  return out;
}

double Node::get_double(const std::string& key, double fallback) const {
  return has(key) ? (*this)[key].as_double() : fallback;
}
long Node::get_int(const std::string& key, long fallback) const {
  return has(key) ? (*this)[key].as_int() : fallback;
}
bool Node::get_bool(const std::string& key, bool fallback) const {
  return has(key) ? (*this)[key].as_bool() : fallback;
}
std::string Node::get_string(const std::string& key, const std::string& fallback) const {
  return has(key) ? (*this)[key].as_string() : fallback;
}

}  // namespace trep::config
