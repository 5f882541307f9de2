// Tests for core/files: SHA-256 against FIPS 180-2 / hashlib vectors, atomic writes, listing.
#include "core/files.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "core/error.h"
#include "../common/temp_dir.h"

namespace muvla::core {
namespace {

namespace fs = std::filesystem;

std::string MakeTempDir(const std::string& name) { return muvla::testing::ScratchDir("files_" + name); }

std::string Pattern(size_t n) {
  std::string s(n, '\0');
  for (size_t i = 0; i < n; ++i) s[i] = char((i * 7 + 3) % 256);
  return s;
}

TEST(Sha256Test, KnownVectors) {
  EXPECT_EQ(Sha256(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

// lengths around the 55/56 and 64-byte padding boundaries (expected values from hashlib)
TEST(Sha256Test, PaddingBoundaries) {
  EXPECT_EQ(Sha256(Pattern(55)),
            "e7313d333c272e639f790978283f9eb392e843d0f29b7016828bb1daa4aac70b");
  EXPECT_EQ(Sha256(Pattern(56)),
            "4324d65f3c103567f5589c710bc08f8523f929a9272e3af36fc968e52abc6c27");
  EXPECT_EQ(Sha256(Pattern(63)),
            "81c80242132f230c3bd41b3e63bbcff16107339549214a99614ff26664625055");
  EXPECT_EQ(Sha256(Pattern(64)),
            "39e3d7b6b5d075d37d053ad89b24b41bef4f3c29760c84447cab3f3be1882241");
  EXPECT_EQ(Sha256(Pattern(65)),
            "aacca6ff74fdbb296d165a45cecfa04e5127bc008770fbbdd48006f2d2fae95e");
  EXPECT_EQ(Sha256(Pattern(119)),
            "9ce7368e4daf32341631b492e80359dc9f594b48453cd0dd5bf0b19279cc177e");
  EXPECT_EQ(Sha256(Pattern(120)),
            "7836b787757e95e58b3ca5aec90b1b004e8deba1e50e9675af9cabf1a13a04b5");
}

TEST(Sha256Test, FileMatchesBytes) {
  std::string dir = MakeTempDir("sha");
  std::string path = dir + "/blob.bin";
  std::string data = Pattern(200000);  // spans several read chunks
  WriteFileAtomic(path, data);
  EXPECT_EQ(Sha256File(path), Sha256(data));
  EXPECT_THROW(Sha256File(dir + "/missing"), Error);
}

TEST(FilesTest, AtomicWriteReplacesAndLeavesNoTemp) {
  std::string dir = MakeTempDir("atomic");
  std::string path = dir + "/out.txt";
  WriteFileAtomic(path, std::string("first"));
  WriteFileAtomic(path, std::string("second, longer"));
  EXPECT_EQ(ReadFile(path), "second, longer");
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 1) << "a temp file was left behind";
  // binary data with NUL bytes survives
  std::string bin("a\0b\0c", 5);
  WriteFileAtomic(path, bin.data(), bin.size());
  EXPECT_EQ(ReadFile(path), bin);
}

TEST(FilesTest, WriteIntoMissingDirectoryFailsNamingPath) {
  std::string dir = MakeTempDir("nodir");
  try {
    WriteFileAtomic(dir + "/no/such/dir/f.txt", std::string("x"));
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no/such/dir/f.txt"), std::string::npos) << e.what();
  }
}

TEST(FilesTest, ReadMissingFileNamesPath) {
  try {
    ReadFile("/nonexistent/muvla/file.bin");
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/muvla/file.bin"), std::string::npos);
  }
}

// `eval --out DIR` once said "not valid JSON": reading a directory says what it is.
TEST(FilesTest, ReadingADirectorySaysItIsADirectory) {
  const std::string dir = MakeTempDir("read_dir");
  try {
    ReadFile(dir);
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'" + dir + "' is a directory, not a file"),
              std::string::npos) << e.what();
  }
}

// The incremental hasher over any split of the bytes equals the one-shot digest.
TEST(Sha256Test, IncrementalUpdatesEqualTheOneShotDigest) {
  const std::string bytes = Pattern(1000);
  for (const size_t split : {size_t(0), size_t(1), size_t(63), size_t(64), size_t(65), size_t(999)}) {
    Sha256Hasher h;
    h.Update(bytes.data(), split);
    h.Update(bytes.data() + split, bytes.size() - split);
    EXPECT_EQ(h.HexDigest(), Sha256(bytes)) << "split at " << split;
  }
}

TEST(FilesTest, MakeDirsAndListFiles) {
  std::string dir = MakeTempDir("list");
  MakeDirs(dir + "/a/b/c");
  MakeDirs(dir + "/a/b/c");  // idempotent
  EXPECT_TRUE(FileExists(dir + "/a/b/c"));
  WriteFileAtomic(dir + "/z.safetensors", std::string("1"));
  WriteFileAtomic(dir + "/m.safetensors", std::string("1"));
  WriteFileAtomic(dir + "/m.json", std::string("1"));
  WriteFileAtomic(dir + "/a/b/c/k.safetensors", std::string("1"));
  auto flat = ListFiles(dir, ".safetensors");
  ASSERT_EQ(flat.size(), 2u);
  EXPECT_EQ(flat[0], dir + "/m.safetensors");
  EXPECT_EQ(flat[1], dir + "/z.safetensors");
  auto deep = ListFilesRecursive(dir, ".safetensors");
  ASSERT_EQ(deep.size(), 3u);
  EXPECT_EQ(deep[0], dir + "/a/b/c/k.safetensors");
  EXPECT_THROW(ListFiles(dir + "/missing", ".x"), Error);
  // a file in the way of MakeDirs
  EXPECT_THROW(MakeDirs(dir + "/m.json/sub"), Error);
}

}  // namespace
}  // namespace muvla::core
