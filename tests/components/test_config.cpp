#include <gtest/gtest.h>

#include "trep/components/config.hpp"

using trep::config::ConfigError;
using trep::config::Node;

namespace {
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Config, MissingKeyIsNamedWithItsPath) {
  const Node root = Node::from_string("base: {mass: 1.0}", "test.yaml");
  EXPECT_EQ(error_of([&] { root["base"]["stiffness"].as_double(); }), "test.yaml: base.stiffness: missing key");
}

TEST(Config, NonFiniteNumbersAreRejected) {
  const Node root = Node::from_string("a: .nan\nb: .inf\nc: 1e999\nd: abc\ne: [1, .nan]", "t.yaml");
  for (const char* key : {"a", "b", "c", "d"}) {
    const std::string msg = error_of([&] { root[key].as_double(); });
    EXPECT_NE(msg.find(std::string("t.yaml: ") + key + ": expected a finite number"), std::string::npos) << msg;
  }
  EXPECT_NE(error_of([&] { root["e"].as_doubles(2); }).find("e[1]: expected a finite number"), std::string::npos);
}

TEST(Config, WrongArraySizeAndUnknownKeys) {
  const Node root = Node::from_string("v: [1, 2]\nx: {a: 1, typo: 2}", "t.yaml");
  EXPECT_NE(error_of([&] { root["v"].as_array<3>(); }).find("v: expected 3 numbers, got 2"), std::string::npos);
  EXPECT_NE(error_of([&] { root["x"].expect_only({"a"}); }).find("x.typo: unknown key"), std::string::npos);
}

TEST(Config, DuplicateKeysAreRejectedByExpectOnly) {
  // yaml-cpp itself accepts both and reads the first, so without the check the second is ignored.
  const Node root = Node::from_string("a: 1\nx: {k: 1, j: 2, k: 3}\nn: {m:, m:}\na: 2", "t.yaml");
  EXPECT_EQ(root["a"].as_int(), 1);
  EXPECT_EQ(error_of([&] { root.expect_only({"a", "x", "n"}); }), "t.yaml: a: duplicate key");
  EXPECT_EQ(error_of([&] { root["x"].expect_only({"k", "j"}); }), "t.yaml: x.k: duplicate key");
  EXPECT_EQ(error_of([&] { root["n"].expect_only({"m"}); }), "t.yaml: n.m: duplicate key");  // null values too
  const Node fine = Node::from_string("a: 1\nb: {a: 2}", "t.yaml");
  EXPECT_EQ(error_of([&] { fine.expect_only({"a", "b"}); }), "");
  EXPECT_EQ(error_of([&] { fine["b"].expect_only({"a"}); }), "");
}

TEST(Config, ValuesParse) {
  const Node root = Node::from_string("n: 2.5\ni: 3\nb: true\ns: pivs\nv: [1, 2, 3]", "t.yaml");
  EXPECT_DOUBLE_EQ(root["n"].as_positive(), 2.5);
  EXPECT_EQ(root["i"].as_int(), 3);
  EXPECT_TRUE(root["b"].as_bool());
  EXPECT_EQ(root["s"].as_string(), "pivs");
  EXPECT_EQ(root["v"].as_array<3>()[2], 3.0);
  EXPECT_EQ(root.get_double("missing", 7.0), 7.0);
}

TEST(Config, InvalidYamlNamesTheLine) {
  EXPECT_NE(error_of([] { Node::from_string("a: [1, 2\nb: 3", "bad.yaml"); }).find("bad.yaml: line"), std::string::npos);
}

TEST(Config, ChoiceNamesTheAllowedValues) {
  const Node root = Node::from_string("law: pivs\nclock: sometimes", "t.yaml");
  EXPECT_EQ(root["law"].as_choice({"pinv", "pivs"}), "pivs");
  EXPECT_EQ(error_of([&] { root["clock"].as_choice({"lockstep", "realtime"}); }),
            "t.yaml: clock: expected lockstep or realtime, got 'sometimes'");
  EXPECT_EQ(error_of([&] { root["clock"].as_choice({"a", "b", "c"}); }), "t.yaml: clock: expected a, b or c, got 'sometimes'");
}
