// Tests for core/json_file: typed, range-checked fields whose errors name the field.
#include "core/json_file.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "../common/error_of.h"

namespace muvla::core {
namespace {

using muvla::testing::ErrorOf;

TEST(JsonFieldTest, ReadsEachTypeAndLeavesAbsentFields) {
  const nlohmann::json j = nlohmann::json::parse(
      R"({"i": -7, "u": 18446744073709551615, "f": 0.5, "fi": 3, "b": true, "s": "x",
          "v": ["a", "b"]})");
  int i = 0;
  uint64_t u = 0;
  float f = 0, fi = 0;
  bool b = false;
  std::string s;
  std::vector<std::string> v;
  int absent = 42;
  ReadJsonField(j, "i", i, "c.json");
  ReadJsonField(j, "u", u, "c.json");
  ReadJsonField(j, "f", f, "c.json");
  ReadJsonField(j, "fi", fi, "c.json");  // an integer is a number
  ReadJsonField(j, "b", b, "c.json");
  ReadJsonField(j, "s", s, "c.json");
  ReadJsonField(j, "v", v, "c.json");
  ReadJsonField(j, "absent", absent, "c.json");
  EXPECT_EQ(i, -7);
  EXPECT_EQ(u, 18446744073709551615ULL);
  EXPECT_FLOAT_EQ(f, 0.5f);
  EXPECT_FLOAT_EQ(fi, 3.0f);
  EXPECT_TRUE(b);
  EXPECT_EQ(s, "x");
  EXPECT_EQ(v, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(absent, 42);
}

// "width": "128" once failed with "type must be number, but is string", naming no field; an
// integer too large for the field once wrapped.
TEST(JsonFieldTest, WrongTypesAndRangesNameTheField) {
  const nlohmann::json j = nlohmann::json::parse(
      R"({"width": "128", "batch": 4294967300, "seed": -1, "lr": 1.5, "flag": 1, "data": ["a", 2],
          "neg": -2147483649})");
  int width = 0, batch = 0, lr_int = 0, neg = 0;
  uint64_t seed = 0;
  bool flag = false;
  std::vector<std::string> data;
  std::string e = ErrorOf([&] { ReadJsonField(j, "width", width, "ck/config.json"); });
  EXPECT_NE(e.find("ck/config.json: field 'width' must be an integer, got \"128\" (a string)"),
            std::string::npos) << e;
  e = ErrorOf([&] { ReadJsonField(j, "batch", batch, "c.json"); });
  EXPECT_NE(e.find("field 'batch' = 4294967300 is out of range [-2147483648, 2147483647]"),
            std::string::npos) << e;
  e = ErrorOf([&] { ReadJsonField(j, "seed", seed, "c.json"); });
  EXPECT_NE(e.find("field 'seed' = -1 is out of range [0, 18446744073709551615]"),
            std::string::npos) << e;
  e = ErrorOf([&] { ReadJsonField(j, "neg", neg, "c.json"); });
  EXPECT_NE(e.find("out of range"), std::string::npos) << e;
  e = ErrorOf([&] { ReadJsonField(j, "lr", lr_int, "c.json"); });  // never truncated
  EXPECT_NE(e.find("field 'lr' must be an integer, got 1.5"), std::string::npos) << e;
  e = ErrorOf([&] { ReadJsonField(j, "flag", flag, "c.json"); });
  EXPECT_NE(e.find("field 'flag' must be a boolean"), std::string::npos) << e;
  e = ErrorOf([&] { ReadJsonField(j, "data", data, "c.json"); });
  EXPECT_NE(e.find("field 'data' must be an array of strings"), std::string::npos) << e;
  float lr = 0;
  e = ErrorOf([&] { ReadJsonField(nlohmann::json::parse(R"({"lr": 1e74})"), "lr", lr, "c.json"); });
  EXPECT_NE(e.find("field 'lr' = 1e+74 is out of range for a 32-bit float"), std::string::npos) << e;
  EXPECT_EQ(width, 0);  // a failed read leaves the value
  EXPECT_EQ(batch, 0);
}

}  // namespace
}  // namespace muvla::core
