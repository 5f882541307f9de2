// Tests for core/config: dotted keys, typed getters, wrong types, unknown-key detection.
#include "core/config.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "../common/error_of.h"

namespace muvla::core {
namespace {

using muvla::testing::ErrorOf;

constexpr const char* kText = R"(
seed = 7
[model]
width = 256
dropout = 0.1
use_memory = true
name = "tiny"
[train]
lr = 3
datasets = ["a", "b"]
)";

TEST(ConfigTest, TypedGettersAndDottedKeys) {
  Config c = Config::Parse(kText, "run.toml");
  EXPECT_EQ(c.GetInt("seed", 0), 7);
  EXPECT_EQ(c.GetInt("model.width", 0), 256);
  EXPECT_DOUBLE_EQ(c.GetDouble("model.dropout", 0), 0.1);
  EXPECT_TRUE(c.GetBool("model.use_memory", false));
  EXPECT_EQ(c.GetString("model.name", ""), "tiny");
  EXPECT_DOUBLE_EQ(c.GetDouble("train.lr", 0), 3.0);  // an integer is accepted as a double
  EXPECT_EQ(c.GetStrings("train.datasets", {}), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(c.GetInt("model.depth", 4), 4);  // absent -> fallback
  EXPECT_TRUE(c.Has("model.width"));
  EXPECT_FALSE(c.Has("model.nope"));
  EXPECT_NO_THROW(c.CheckAllKeysUsed());
}

TEST(ConfigTest, AskingWhetherAKeyIsThereIsNotAUse) {
  Config c = Config::Parse("[model]\nwidth = 4\ndepth = 2\n", "run.toml");
  EXPECT_TRUE(c.Has("model"));  // a table: Has must not mark its leaves as used
  EXPECT_TRUE(c.Has("model.depth"));
  EXPECT_EQ(c.GetInt("model.width", 0), 4);
  std::string e = ErrorOf([&] { c.CheckAllKeysUsed(); });
  EXPECT_NE(e.find("model.depth"), std::string::npos) << e;
  EXPECT_EQ(e.find("model.width"), std::string::npos) << e;
}

TEST(ConfigTest, WrongTypeNamesKeyAndType) {
  Config c = Config::Parse(kText, "run.toml");
  std::string e = ErrorOf([&] { c.GetInt("model.dropout", 0); });
  EXPECT_NE(e.find("model.dropout"), std::string::npos) << e;
  EXPECT_NE(e.find("integer"), std::string::npos) << e;
  EXPECT_NE(e.find("float"), std::string::npos) << e;
  e = ErrorOf([&] { c.GetString("model.width", ""); });
  EXPECT_NE(e.find("must be a string"), std::string::npos) << e;
  e = ErrorOf([&] { c.GetBool("model.name", false); });
  EXPECT_NE(e.find("boolean"), std::string::npos) << e;
  e = ErrorOf([&] { c.GetInt("seed.sub", 0); });
  EXPECT_NE(e.find("not a table"), std::string::npos) << e;
}

// An integer is range-checked against the type it is read into: 4294967300 once became batch 4,
// a negative seed a huge unsigned one.
TEST(ConfigTest, IntegersOutOfTheirTypesRangeNameKeyValueAndRange) {
  const Config c = Config::Parse(
      "big = 4294967300\nneg = -5\nok = 2147483647\nmin = -2147483648\nhuge = 9223372036854775807\n",
      "run.toml");
  std::string e = ErrorOf([&] { c.GetInteger<int>("big", 0); });
  EXPECT_NE(e.find("run.toml: key 'big' = 4294967300 is out of range [-2147483648, 2147483647]"),
            std::string::npos) << e;
  e = ErrorOf([&] { c.GetInteger<uint64_t>("neg", 0); });
  EXPECT_NE(e.find("key 'neg' = -5 is out of range [0, "), std::string::npos) << e;
  EXPECT_EQ(c.GetInteger<int>("ok", 0), 2147483647);
  EXPECT_EQ(c.GetInteger<int>("min", 0), -2147483648);
  EXPECT_EQ(c.GetInteger<uint64_t>("huge", 0), 9223372036854775807ULL);
  EXPECT_EQ(c.GetInteger<int>("absent", 17), 17);
  EXPECT_EQ(c.GetInteger<uint64_t>("absent", 18446744073709551615ULL), 18446744073709551615ULL);
  e = ErrorOf([&] { c.GetInteger<int>("huge", 0); });
  EXPECT_NE(e.find("out of range"), std::string::npos) << e;
}

// TOML's inf and nan are no setting's value (an lr of nan once loaded, found by fuzzing).
TEST(ConfigTest, NonFiniteFloatsAreRefusedNamingTheKey) {
  const Config c = Config::Parse("a = nan\nb = inf\nc = -inf\nd = 1.5\n", "run.toml");
  for (const char* key : {"a", "b", "c"}) {
    const std::string e = ErrorOf([&] { c.GetDouble(key, 0); });
    EXPECT_NE(e.find(std::string("run.toml: key '") + key + "' = "), std::string::npos) << e;
    EXPECT_NE(e.find("is not a finite number"), std::string::npos) << e;
  }
  EXPECT_DOUBLE_EQ(c.GetDouble("d", 0), 1.5);
  // finite as a double, inf as a float (an lr of 1e74 once became inf)
  const Config big = Config::Parse("lr = 1e74\nok = 3.0e38\n", "run.toml");
  const std::string e = ErrorOf([&] { big.GetFloat("lr", 0); });
  EXPECT_NE(e.find("run.toml: key 'lr' = 1e+74 is out of range for a 32-bit float"),
            std::string::npos) << e;
  EXPECT_FLOAT_EQ(big.GetFloat("ok", 0), 3.0e38f);
}

TEST(ConfigTest, UnknownKeysAreListedWithFileName) {
  Config c = Config::Parse(kText, "run.toml");
  c.GetInt("seed", 0);
  c.GetInt("model.width", 0);
  c.GetDouble("model.dropout", 0);
  c.GetBool("model.use_memory", false);
  std::string e = ErrorOf([&] { c.CheckAllKeysUsed(); });
  EXPECT_NE(e.find("run.toml"), std::string::npos) << e;
  EXPECT_NE(e.find("model.name"), std::string::npos) << e;
  EXPECT_NE(e.find("train.lr"), std::string::npos) << e;
  EXPECT_NE(e.find("train.datasets"), std::string::npos) << e;
  EXPECT_EQ(e.find("model.width"), std::string::npos) << e;
}

TEST(ConfigTest, ParseErrorHasLineAndColumn) {
  std::string e = ErrorOf([] { Config::Parse("a = 1\nb = = 2\n", "bad.toml"); });
  EXPECT_NE(e.find("bad.toml:2:"), std::string::npos) << e;
  EXPECT_THROW(Config::Load("/nonexistent/run.toml"), Error);
}

}  // namespace
}  // namespace muvla::core
