#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <chrono>

#include "trep/components/command_line.hpp"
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

TEST(Config, DuplicateKeysAreRejectedAtLoad) {
  // yaml-cpp itself accepts both and reads the first, so without the check the second is ignored.
  EXPECT_EQ(error_of([] { Node::from_string("a: 1\nx: {k: 1, j: 2}\na: 2", "t.yaml"); }), "t.yaml: a: duplicate key");
  EXPECT_EQ(error_of([] { Node::from_string("x: {k: 1, j: 2, k: 3}", "t.yaml"); }), "t.yaml: x.k: duplicate key");
  EXPECT_EQ(error_of([] { Node::from_string("n: {m:, m:}", "t.yaml"); }), "t.yaml: n.m: duplicate key");  // null values too
  // In lists of mappings, at any depth, and in sections no parser reads with expect_only.
  EXPECT_EQ(error_of([] { Node::from_string("l: [{a: 1}, {b: {c: 1, c: 2}}]", "t.yaml"); }),
            "t.yaml: l[1].b.c: duplicate key");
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

TEST(Config, RangesNameTheKeyAndTheRange) {
  const Node root = Node::from_string("a: 1.0e12\nb: 0\nc: 7\nv: [1, 2, 300]\nd: 0.5", "t.yaml");
  EXPECT_EQ(error_of([&] { root["a"].as_in(0.01, 2.0); }), "t.yaml: a: must be in [0.01, 2], got 1000000000000");
  EXPECT_EQ(error_of([&] { root["b"].as_positive_up_to(1.0); }), "t.yaml: b: must be in (0, 1], got 0");
  EXPECT_EQ(error_of([&] { root["c"].as_int_in(0, 5); }), "t.yaml: c: must be an integer in [0, 5], got 7");
  EXPECT_EQ(error_of([&] { root["v"].as_array_in<3>(0.0, 10.0); }), "t.yaml: v[2]: must be in [0, 10], got 300");
  EXPECT_DOUBLE_EQ(root["d"].as_positive_up_to(0.5), 0.5);
  EXPECT_EQ(root["c"].as_int_in(7, 7), 7);
}

TEST(Config, DocumentsThatAreNoConfiguration) {
  EXPECT_EQ(error_of([] { Node::from_string("", "e.yaml"); }),
            "e.yaml: (top level): expected a mapping of keys, got an empty document");
  EXPECT_EQ(error_of([] { Node::from_string("# only a comment\n", "e.yaml"); }),
            "e.yaml: (top level): expected a mapping of keys, got an empty document");
  EXPECT_EQ(error_of([] { Node::from_string("[1, 2]", "l.yaml"); }),
            "l.yaml: (top level): expected a mapping of keys, got a single value or a list");
  EXPECT_EQ(error_of([] { Node::from_string(std::string("a: 1\0\x01\x02", 7), "b.yaml"); }),
            "b.yaml: holds NUL bytes: not a YAML text file");
  EXPECT_EQ(error_of([] { Node::from_string("{[1]: 2}", "k.yaml"); }), "k.yaml: (top level): a key must be a plain value");
  // A control character in a key stays on the message's one line.
  EXPECT_EQ(error_of([] { Node::from_string("\"a\\nb\": 1\n\"a\\nb\": 2", "c.yaml"); }), "c.yaml: a\\x0ab: duplicate key");
}

TEST(Config, AliasBombIsBoundedAndRejected) {
  // "Billion laughs": 9 levels of 10 aliases each, 10^9 values if walked naively.
  std::string text = "l0: &l0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i <= 9; ++i) {
    text += fmt::format("l{}: &l{} [", i, i);
    for (int k = 0; k < 10; ++k) text += fmt::format("{}*l{}", k ? ", " : "", i - 1);
    text += "]\n";
  }
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_NE(error_of([&] { Node::from_string(text, "bomb.yaml"); }).find("bomb.yaml: more than 100000 values"),
            std::string::npos);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
  // Deep nesting is yaml-cpp's own depth limit: an error, not a stack overflow.
  EXPECT_NE(error_of([] { Node::from_string("a: " + std::string(100000, '['), "deep.yaml"); }).find("deep.yaml: line"),
            std::string::npos);
}

TEST(CommandLine, NumericFlagsAreFiniteAndInRangeWithShortMessages) {
  auto parse = [](std::vector<std::string> args) {
    CLI::App app;
    double radius = 0.07, period = 1;
    long count = 0;
    app.add_option("--radius", radius)->check(trep::finite_in(0.001, 0.5, "m"));
    app.add_option("--period", period)->check(trep::positive_up_to(600, "s"));
    app.add_option("--count", count)->check(trep::integer_in(0, 64));
    std::reverse(args.begin(), args.end());
    try {
      app.parse(args);
      return std::string();
    } catch (const CLI::ParseError& e) {
      return std::string(e.what());
    }
  };
  EXPECT_EQ(parse({"--radius", "-1"}), "--radius: expected a finite number in [0.001, 0.5] m, got -1");
  EXPECT_EQ(parse({"--radius", "nan"}), "--radius: expected a finite number in [0.001, 0.5] m, got nan");
  EXPECT_EQ(parse({"--radius", "inf"}), "--radius: expected a finite number in [0.001, 0.5] m, got inf");
  EXPECT_EQ(parse({"--radius", "0.1x"}), "--radius: expected a finite number in [0.001, 0.5] m, got 0.1x");
  EXPECT_EQ(parse({"--radius", "1e999"}), "--radius: expected a finite number in [0.001, 0.5] m, got 1e999");
  EXPECT_EQ(parse({"--period", "0"}), "--period: expected a finite number in (0, 600] s, got 0");
  EXPECT_EQ(parse({"--period", "1e30"}), "--period: expected a finite number in (0, 600] s, got 1e30");
  EXPECT_EQ(parse({"--count", "65"}), "--count: expected an integer in 0..64, got 65");
  EXPECT_EQ(parse({"--count", "1.5"}), "--count: expected an integer in 0..64, got 1.5");
  EXPECT_EQ(parse({"--radius", "0.5", "--period", "600", "--count", "0"}), "");
}
