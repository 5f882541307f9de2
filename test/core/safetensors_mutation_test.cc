// Deterministic mutation fuzzing of ParseSafetensors (runs in CI; fuzz/ holds the libFuzzer
// target for longer runs). Each mutant must either parse or throw core::Error: any other
// exception fails the test, a crash fails the binary. A mutant that parses must survive a
// serialise/parse round trip unchanged.
#include <algorithm>
#include <cstring>
#include <string>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/rng.h"
#include "core/safetensors.h"

namespace muvla::core {
namespace {

SafetensorsFile Base() {
  SafetensorsFile f;
  std::vector<float> w(24);
  for (int i = 0; i < 24; ++i) w[i] = float(i) * 0.25f;
  std::vector<int64_t> idx = {1, 2, 3, 4};
  std::vector<uint8_t> img(2 * 4 * 4 * 3, 7);
  uint16_t bf = 0x3f80;
  f.tensors["layer.weight"] = MakeTensor(DType::kF32, {4, 6}, w.data());
  f.tensors["index"] = MakeTensor(DType::kI64, {2, 2}, idx.data());
  f.tensors["image.base"] = MakeTensor(DType::kU8, {2, 4, 4, 3}, img.data());
  f.tensors["scale"] = MakeTensor(DType::kBF16, {}, &bf);
  f.tensors["none"] = MakeTensor(DType::kF64, {0}, nullptr);
  f.metadata["format"] = "muvla-episode";
  f.metadata["cameras"] = "base";
  return f;
}

// One random mutation of `s`, biased towards the 8-byte prefix and the JSON header.
void Mutate(Rng& rng, size_t header_end, std::string* s) {
  static const char kJsonChars[] = "{}[]\":,-0123456789 eE.tfn\\u\x80\xff";
  const int op = int(rng.UniformInt(0, 8));
  const size_t size = s->size();
  auto pos_in_header = [&] {
    return size_t(rng.UniformInt(0, int64_t(std::min(header_end, size)) - 1));
  };
  auto pos_any = [&] { return size_t(rng.UniformInt(0, int64_t(size) - 1)); };
  switch (op) {
    case 0: {  // flip 1-4 bits anywhere
      int flips = int(rng.UniformInt(1, 4));
      for (int i = 0; i < flips; ++i) (*s)[pos_any()] ^= char(1 << rng.UniformInt(0, 7));
      break;
    }
    case 1:  // a JSON-significant character in the header
      (*s)[pos_in_header()] = kJsonChars[rng.UniformInt(0, sizeof(kJsonChars) - 2)];
      break;
    case 2:  // truncate
      s->resize(size_t(rng.UniformInt(0, int64_t(size) - 1)));
      break;
    case 3: {  // insert random bytes
      std::string ins(size_t(rng.UniformInt(1, 16)), '\0');
      for (char& c : ins) c = char(rng.UniformInt(0, 255));
      s->insert(pos_any(), ins);
      break;
    }
    case 4: {  // delete a run
      size_t p = pos_any();
      s->erase(p, size_t(rng.UniformInt(1, 16)));
      break;
    }
    case 5: {  // rewrite the header size N
      uint64_t n = 0;
      for (int i = 7; i >= 0; --i) n = (n << 8) | uint8_t((*s)[i]);
      int64_t choice = rng.UniformInt(0, 3);
      if (choice == 0) n += uint64_t(rng.UniformInt(-16, 16));
      if (choice == 1) n = rng.NextU64();
      if (choice == 2) n = uint64_t(rng.UniformInt(0, 200));
      if (choice == 3) n = 100000000ULL + uint64_t(rng.UniformInt(-2, 2));
      for (int i = 0; i < 8; ++i) (*s)[i] = char((n >> (8 * i)) & 0xff);
      break;
    }
    case 6: {  // replace a digit run in the header with a big, negative or float number
      static const char* kNumbers[] = {"18446744073709551615", "-1", "1.5",        "1e3",
                                       "9223372036854775808",  "0",  "99999999999"};
      size_t p = pos_in_header();
      size_t b = s->find_first_of("0123456789", p);
      if (b == std::string::npos || b >= header_end) break;
      size_t e = s->find_first_not_of("0123456789", b);
      s->replace(b, e - b, kNumbers[rng.UniformInt(0, 6)]);
      break;
    }
    case 7: {  // duplicate a header segment (creates duplicate keys and odd nesting)
      size_t p = pos_in_header();
      size_t len = size_t(rng.UniformInt(1, 40));
      std::string seg = s->substr(p, len);
      s->insert(pos_in_header(), seg);
      break;
    }
    default: {  // swap dtype names
      static const char* kTypes[] = {"F32", "F64", "U8", "BOOL", "BF16", "F8_E4M3", "X", "I64"};
      size_t p = s->find("\"dtype\":\"", pos_in_header());
      if (p == std::string::npos || p >= header_end) break;
      size_t b = p + 9;
      size_t e = s->find('"', b);
      if (e == std::string::npos) break;
      s->replace(b, e - b, kTypes[rng.UniformInt(0, 7)]);
      break;
    }
  }
}

TEST(SafetensorsMutationTest, ParsesOrThrowsError) {
  const std::string base = SerializeSafetensors(Base());
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | uint8_t(base[i]);
  const size_t header_end = 8 + n;

  Rng rng(20240601);
  int parsed = 0, rejected = 0;
  const int kIterations = 4000;
  for (int it = 0; it < kIterations; ++it) {
    std::string s = base;
    int rounds = int(rng.UniformInt(1, 3));
    for (int r = 0; r < rounds && !s.empty(); ++r) Mutate(rng, header_end, &s);
    // the layout-only parse (mapped files) makes the same decision, and its offsets point at
    // the bytes the copying parse returns
    const auto* data = reinterpret_cast<const uint8_t*>(s.data());
    bool layout_ok = true;
    SafetensorsFile layout;
    try {
      layout = ParseSafetensorsLayout(data, s.size(), "mutant");
    } catch (const Error&) {
      layout_ok = false;
    }
    try {
      SafetensorsFile f = ParseSafetensors(data, s.size(), "mutant");
      ++parsed;
      ASSERT_TRUE(layout_ok) << "iteration " << it << ": only the layout parse refused it";
      for (const auto& [name, t] : f.tensors) {
        const TensorData& l = layout.at(name);
        ASSERT_TRUE(l.bytes.empty()) << "iteration " << it << " tensor " << name;
        ASSERT_EQ(l.file_offset, t.file_offset) << "iteration " << it << " tensor " << name;
        ASSERT_TRUE(std::equal(t.bytes.begin(), t.bytes.end(), data + l.file_offset))
            << "iteration " << it << " tensor " << name;
      }
      // what parses must be internally consistent: it re-serialises and parses back equal
      std::string again = SerializeSafetensors(f);
      SafetensorsFile g = ParseSafetensors(reinterpret_cast<const uint8_t*>(again.data()),
                                           again.size(), "reserialised");
      ASSERT_EQ(g.tensors.size(), f.tensors.size()) << "iteration " << it;
      for (const auto& [name, t] : f.tensors) {
        ASSERT_EQ(g.at(name).bytes, t.bytes) << "iteration " << it << " tensor " << name;
        ASSERT_EQ(g.at(name).shape, t.shape) << "iteration " << it << " tensor " << name;
      }
      ASSERT_EQ(g.metadata, f.metadata) << "iteration " << it;
    } catch (const Error& e) {
      ASSERT_FALSE(layout_ok) << "iteration " << it << ": only the copying parse refused it";
      ++rejected;
      ASSERT_NE(std::string(e.what()).find("mutant"), std::string::npos)
          << "iteration " << it << ": error does not name the source: " << e.what();
    } catch (const std::exception& e) {
      FAIL() << "iteration " << it << ": non-Error exception: " << e.what();
    }
  }
  // both outcomes must occur, otherwise the mutator is not exercising the parser
  EXPECT_GT(parsed, 50);
  EXPECT_GT(rejected, kIterations / 2);
  std::printf("mutants: %d parsed, %d rejected\n", parsed, rejected);
}

}  // namespace
}  // namespace muvla::core
