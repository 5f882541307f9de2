// Checked file I/O. Every write is atomic: data goes to "<path>.tmp.<pid>" and is renamed over
// the destination only once it is complete, so a crash never leaves a half-written file.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace muvla::core {

// A whole file mapped read-only into memory (mmap): the bytes are read on first touch and live
// in the page cache, shared by every process that maps the same file and given back by the
// kernel under memory pressure. Every writer here replaces a file by rename, so a mapping keeps
// the bytes it was opened with. Shared ownership: views into data() stay valid while a
// shared_ptr to the mapping lives.
class MappedFile {
 public:
  static std::shared_ptr<const MappedFile> Open(const std::string& path);  // Error naming it
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  const uint8_t* data() const { return data_; }
  size_t size() const { return size_; }

 private:
  MappedFile() = default;
  const uint8_t* data_ = nullptr;  // nullptr for an empty file
  size_t size_ = 0;
};

std::string ReadFile(const std::string& path);             // throws Error naming the path
void WriteFileAtomic(const std::string& path, const std::string& bytes);
void WriteFileAtomic(const std::string& path, const void* data, size_t size);
bool FileExists(const std::string& path);
void MakeDirs(const std::string& path);                       // mkdir -p
// Full paths of the regular files directly in `dir` whose name ends with `suffix`, sorted.
std::vector<std::string> ListFiles(const std::string& dir, const std::string& suffix);
// As ListFiles, but descends into subdirectories; sorted by full path.
std::vector<std::string> ListFilesRecursive(const std::string& dir, const std::string& suffix);
// Incremental SHA-256 (FIPS 180-4): Update with the bytes in order, then HexDigest once.
class Sha256Hasher {
 public:
  void Update(const void* data, size_t size);
  std::string HexDigest();  // lowercase hex; the hasher is spent afterwards

 private:
  void Compress(const uint8_t* block);
  uint32_t h_[8] = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                    0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  uint8_t block_[64] = {};
  size_t fill_ = 0;
  uint64_t total_ = 0;
};

// Hex SHA-256 of a file's contents (checkpoint hashes in results).
std::string Sha256File(const std::string& path);
std::string Sha256(const std::string& bytes);

}  // namespace muvla::core
