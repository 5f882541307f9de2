// Tests for core/safetensors: bit-exact round trips for every dtype, the writer's layout, every
// reader check of spec §1.2 (each with the message it must give) and a cross-check with an
// independent numpy reader/writer when python3 + numpy are available.
#include "core/safetensors.h"

#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <functional>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "../common/error_of.h"
#include "../common/temp_dir.h"
#include "core/files.h"

namespace muvla::core {
namespace {

const DType kAllDTypes[] = {DType::kBool, DType::kU8,   DType::kI8,  DType::kI16, DType::kU16,
                            DType::kF16,  DType::kBF16, DType::kI32, DType::kU32, DType::kF32,
                            DType::kF64,  DType::kI64,  DType::kU64};

// 8-byte little-endian N, then `header` verbatim, then `buffer`.
std::string Build(const std::string& header, const std::string& buffer) {
  std::string out;
  uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) out.push_back(char((n >> (8 * i)) & 0xff));
  return out + header + buffer;
}

SafetensorsFile Parse(const std::string& bytes, const std::string& source = "test.safetensors") {
  return ParseSafetensors(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), source);
}

// The Error message of parsing `bytes`, or "" when it parses.
std::string ParseError(const std::string& bytes) {
  return testing::ErrorOf([&] { Parse(bytes); });
}

#define EXPECT_MESSAGE(msg, ...)                                                         \
  do {                                                                                   \
    std::string m_ = (msg);                                                              \
    ASSERT_FALSE(m_.empty()) << "expected an Error";                                     \
    EXPECT_NE(m_.find("test.safetensors"), std::string::npos) << "no source in: " << m_; \
    for (const char* s_ : {__VA_ARGS__}) {                                               \
      EXPECT_NE(m_.find(s_), std::string::npos) << "'" << s_ << "' not in: " << m_;      \
    }                                                                                    \
  } while (0)

SafetensorsFile SampleFile() {
  SafetensorsFile f;
  uint32_t seed = 12345;
  for (DType d : kAllDTypes) {
    TensorData t;
    t.dtype = d;
    t.shape = {2, 3};
    t.bytes.resize(6 * DTypeSize(d));
    for (auto& b : t.bytes) {
      seed = seed * 1664525u + 1013904223u;
      b = uint8_t(seed >> 24);
    }
    if (d == DType::kBool) {
      for (auto& b : t.bytes) b &= 1;
    }
    f.tensors[std::string("t_") + DTypeName(d)] = t;
  }
  // a quiet-NaN payload, a scalar (shape []) and an empty tensor
  uint32_t nan_bits = 0x7fc01234u;
  f.tensors["nan"] = MakeTensor(DType::kF32, {1}, &nan_bits);
  double pi = 3.14159;
  f.tensors["scalar"] = MakeTensor(DType::kF64, {}, &pi);
  f.tensors["empty"] = MakeTensor(DType::kI64, {0, 4}, nullptr);
  f.metadata["format"] = "pt";
  f.metadata["note"] = "unicode \xc3\xa9 and \"quotes\"";
  return f;
}

TEST(SafetensorsTest, RoundTripAllDTypesBitExact) {
  SafetensorsFile f = SampleFile();
  std::string bytes = SerializeSafetensors(f);
  SafetensorsFile g = Parse(bytes);
  ASSERT_EQ(g.tensors.size(), f.tensors.size());
  for (const auto& [name, t] : f.tensors) {
    ASSERT_TRUE(g.has(name)) << name;
    const TensorData& u = g.at(name);
    EXPECT_EQ(u.dtype, t.dtype) << name;
    EXPECT_EQ(u.shape, t.shape) << name;
    EXPECT_EQ(u.bytes, t.bytes) << name;
  }
  EXPECT_EQ(g.metadata, f.metadata);
  EXPECT_EQ(g.at("scalar").numel(), 1);
  EXPECT_EQ(g.at("empty").numel(), 0);
  // serialising the parsed file gives the same bytes
  EXPECT_EQ(SerializeSafetensors(g), bytes);
}

TEST(SafetensorsTest, WriterLayout) {
  SafetensorsFile f = SampleFile();
  std::string bytes = SerializeSafetensors(f);
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | uint8_t(bytes[i]);
  EXPECT_EQ(n % 8, 0u);
  std::string header = bytes.substr(8, n);
  EXPECT_EQ(header[0], '{');
  size_t last = header.find_last_not_of(' ');
  EXPECT_EQ(header[last], '}');
  EXPECT_LT(n - 1 - last, 8u);  // at most 7 spaces of padding

  // tensors sorted by name and packed back to back from offset 0
  nlohmann::json j = nlohmann::json::parse(header);
  uint64_t cursor = 0;
  for (const auto& [name, t] : f.tensors) {
    auto off = j.at(name).at("data_offsets");
    EXPECT_EQ(off[0].get<uint64_t>(), cursor) << name;
    cursor += t.bytes.size();
    EXPECT_EQ(off[1].get<uint64_t>(), cursor) << name;
    EXPECT_EQ(j.at(name).at("dtype").get<std::string>(), DTypeName(t.dtype));
  }
  EXPECT_EQ(bytes.size(), 8 + n + cursor);
}

TEST(SafetensorsTest, FileRoundTripIsAtomic) {
  const std::string path = muvla::testing::ScratchDir("st") + "/file.safetensors";
  SafetensorsFile f = SampleFile();
  WriteSafetensors(path, f);
  EXPECT_FALSE(FileExists(path + ".tmp." + std::to_string(getpid())));
  SafetensorsFile g = ReadSafetensors(path);
  EXPECT_EQ(g.at("t_F32").bytes, f.at("t_F32").bytes);
  try {
    g.at("nope");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("t_F32"), std::string::npos) << "should list tensors";
  }
}

TEST(SafetensorsTest, WriterRejectsInconsistentTensor) {
  SafetensorsFile f;
  TensorData t;
  t.dtype = DType::kF32;
  t.shape = {3};
  t.bytes.resize(8);
  f.tensors["w"] = t;
  EXPECT_THROW(SerializeSafetensors(f), Error);
  EXPECT_THROW(DTypeFromName("F8_E4M3"), Error);
}

TEST(SafetensorsTest, TruncatedFile) {
  std::string good =
      Build(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})", std::string(8, '\1'));
  ASSERT_EQ(ParseError(good), "");
  EXPECT_MESSAGE(ParseError(good.substr(0, 5)), "truncated", "at least 8");
  EXPECT_MESSAGE(ParseError(good.substr(0, 20)), "truncated", "header size");
  EXPECT_MESSAGE(ParseError(good.substr(0, good.size() - 1)), "'a'", "run past the end",
                 "truncated");
}

TEST(SafetensorsTest, HeaderSizeLimit) {
  std::string bytes(16, ' ');
  uint64_t n = 200000000;
  for (int i = 0; i < 8; ++i) bytes[i] = char((n >> (8 * i)) & 0xff);
  EXPECT_MESSAGE(ParseError(bytes), "exceeds the limit");
}

TEST(SafetensorsTest, BadHeaderJson) {
  EXPECT_MESSAGE(ParseError(Build(R"({"a": {"dtype": )", "")), "not valid JSON");
  EXPECT_MESSAGE(ParseError(Build(R"( {})", "")), "starting with '{'");
  EXPECT_MESSAGE(ParseError(Build(R"([1, 2])", "")), "starting with '{'");
  EXPECT_MESSAGE(ParseError(Build("{}  x", "")), "not valid JSON");
  EXPECT_MESSAGE(ParseError(Build("{\"\xff\": 1}", "")), "not valid JSON");  // bad UTF-8
  EXPECT_MESSAGE(ParseError(Build(R"({"a": 3})", "")), "'a'", "must be an object");
  // an empty header padded with spaces is valid
  EXPECT_EQ(ParseError(Build("{}      ", "")), "");
}

TEST(SafetensorsTest, NonStringMetadata) {
  EXPECT_MESSAGE(ParseError(Build(R"({"__metadata__": {"k": "v", "n": 1}})", "")), "__metadata__",
                 "'n'", "must be a string");
  EXPECT_MESSAGE(ParseError(Build(R"({"__metadata__": ["x"]})", "")), "__metadata__");
}

TEST(SafetensorsTest, OverlappingOffsets) {
  std::string h = R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                  R"("b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})";
  EXPECT_MESSAGE(ParseError(Build(h, std::string(12, '\0'))), "overlaps", "'a'", "'b'");
  std::string gap = R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})";
  EXPECT_MESSAGE(ParseError(Build(gap, std::string(8, '\0'))), "gap", "'a'");
  std::string inverted = R"({"a":{"dtype":"F32","shape":[0],"data_offsets":[8,4]}})";
  EXPECT_MESSAGE(ParseError(Build(inverted, std::string(8, '\0'))), "begin > end");
}

TEST(SafetensorsTest, WrongByteSizeForDTypeAndShape) {
  std::string h = R"({"w":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})";
  EXPECT_MESSAGE(ParseError(Build(h, std::string(8, '\0'))), "'w'", "8 bytes", "needs", "12");
  std::string i64 = R"({"w":{"dtype":"I64","shape":[2,2],"data_offsets":[0,16]}})";
  EXPECT_MESSAGE(ParseError(Build(i64, std::string(16, '\0'))), "I64", "[2, 2]", "32");
}

TEST(SafetensorsTest, UnknownDType) {
  std::string h = R"({"w":{"dtype":"F7","shape":[1],"data_offsets":[0,1]}})";
  EXPECT_MESSAGE(ParseError(Build(h, "x")), "'w'", "'F7'", "supported", "BF16");
}

TEST(SafetensorsTest, BadShapeEntries) {
  std::string neg = R"({"w":{"dtype":"U8","shape":[-1],"data_offsets":[0,1]}})";
  EXPECT_MESSAGE(ParseError(Build(neg, "x")), "'w'", "non-negative integer");
  std::string flt = R"({"w":{"dtype":"U8","shape":[1.0],"data_offsets":[0,1]}})";
  EXPECT_MESSAGE(ParseError(Build(flt, "x")), "'w'", "non-negative integer");
  std::string str = R"({"w":{"dtype":"U8","shape":["1"],"data_offsets":[0,1]}})";
  EXPECT_MESSAGE(ParseError(Build(str, "x")), "'w'", "non-negative integer");
  std::string huge = R"({"w":{"dtype":"F64","shape":[4294967296,4294967296],)"
                     R"("data_offsets":[0,1]}})";
  EXPECT_MESSAGE(ParseError(Build(huge, "x")), "'w'", "overflows");
  std::string missing = R"({"w":{"dtype":"U8","data_offsets":[0,1]}})";
  EXPECT_MESSAGE(ParseError(Build(missing, "x")), "'w'", "shape");
  std::string offsets = R"({"w":{"dtype":"U8","shape":[1],"data_offsets":[0]}})";
  EXPECT_MESSAGE(ParseError(Build(offsets, "x")), "'w'", "data_offsets");
  std::string extra = R"({"w":{"dtype":"U8","shape":[1],"data_offsets":[0,1],"x":1}})";
  EXPECT_MESSAGE(ParseError(Build(extra, "x")), "'w'", "unexpected field 'x'");
}

TEST(SafetensorsTest, DuplicateKey) {
  std::string h = R"({"w":{"dtype":"U8","shape":[1],"data_offsets":[0,1]},)"
                  R"("w":{"dtype":"U8","shape":[1],"data_offsets":[1,2]}})";
  EXPECT_MESSAGE(ParseError(Build(h, "xy")), "duplicate key 'w'");
  std::string nested = R"({"w":{"dtype":"U8","dtype":"U8","shape":[1],"data_offsets":[0,1]}})";
  EXPECT_MESSAGE(ParseError(Build(nested, "x")), "duplicate key 'dtype");
  std::string meta = R"({"__metadata__":{"a":"1","a":"2"}})";
  EXPECT_MESSAGE(ParseError(Build(meta, "")), "duplicate key 'a");
  // the same key in two different objects is fine
  std::string ok = R"({"__metadata__":{"dtype":"x"},"w":{"dtype":"U8","shape":[1],)"
                   R"("data_offsets":[0,1]}})";
  EXPECT_EQ(ParseError(Build(ok, "x")), "");
}

TEST(SafetensorsTest, FileSizeMismatch) {
  std::string good = SerializeSafetensors(SampleFile());
  EXPECT_MESSAGE(ParseError(good + "abcd"), "file size mismatch");
}

// ---------------------------------------------------------------------------------------------
// Cross-check against test/core/safetensors_crosscheck.py, an independent numpy implementation.

std::string FindPythonWithNumpy() {
  for (const char* py : {"/usr/bin/python3", "python3"}) {
    std::string cmd = std::string(py) + " -c 'import numpy' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) return py;
  }
  return "";
}

TEST(SafetensorsTest, CrossCheckWithNumpy) {
  std::string py = FindPythonWithNumpy();
  if (py.empty()) GTEST_SKIP() << "python3 with numpy not found";
  const std::string dir = muvla::testing::ScratchDir("stx");
  std::string script = std::string(MUVLA_SOURCE_DIR) + "/test/core/safetensors_crosscheck.py";

  // C++ writes, numpy reads: values follow a formula the script recomputes
  SafetensorsFile f;
  std::vector<float> a(12);
  for (int i = 0; i < 12; ++i) a[i] = 0.5f * float(i) - 2.0f;
  std::vector<int64_t> b(6);
  for (int i = 0; i < 6; ++i) b[i] = int64_t(i) * 1000000007LL - 3;
  std::vector<uint8_t> c(24);
  for (int i = 0; i < 24; ++i) c[i] = uint8_t(i * 11);
  std::vector<uint16_t> h = {0x3c00, 0xc000, 0x7bff};  // float16 1, -2, 65504
  f.tensors["a"] = MakeTensor(DType::kF32, {3, 4}, a.data());
  f.tensors["b"] = MakeTensor(DType::kI64, {6}, b.data());
  f.tensors["c.img"] = MakeTensor(DType::kU8, {2, 3, 4}, c.data());
  f.tensors["h"] = MakeTensor(DType::kF16, {3}, h.data());
  f.metadata["format"] = "muvla-test";
  WriteSafetensors(dir + "/from_cpp.safetensors", f);

  std::string cmd = py + " " + script + " " + dir;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "python cross-check failed: " << cmd;

  // numpy writes (its own layout, tensors not in name order), C++ reads
  SafetensorsFile g = ReadSafetensors(dir + "/from_numpy.safetensors");
  EXPECT_EQ(g.metadata.at("writer"), "numpy");
  const TensorData& z = g.at("z");
  ASSERT_EQ(z.dtype, DType::kF64);
  ASSERT_EQ(z.shape, (std::vector<int64_t>{2, 2}));
  EXPECT_EQ(z.as<double>()[3], 0.25 * 3 + 1.0);
  const TensorData& y = g.at("y");
  ASSERT_EQ(y.dtype, DType::kI16);
  EXPECT_EQ(y.as<int16_t>()[4], -4 * 300);
  const TensorData& flag = g.at("flag");
  ASSERT_EQ(flag.dtype, DType::kBool);
  EXPECT_EQ(flag.bytes, (std::vector<uint8_t>{1, 0, 1}));
}

}  // namespace
}  // namespace muvla::core
