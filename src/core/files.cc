// Checked file I/O: whole-file reads, atomic writes (temp + fsync + rename), directory helpers
// and a self-contained SHA-256 (FIPS 180-4) for checkpoint and dataset hashes.
#include "core/files.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace muvla::core {

namespace fs = std::filesystem;

std::string ReadFile(const std::string& path) {
  std::error_code ec;
  MUVLA_CHECK(!fs::is_directory(path, ec), "'{}' is a directory, not a file", path);
  std::ifstream in(path, std::ios::binary);
  MUVLA_CHECK(in.good(), "cannot open '{}' for reading: {}", path, std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  MUVLA_CHECK(!in.bad(), "error while reading '{}'", path);
  return ss.str();
}

std::shared_ptr<const MappedFile> MappedFile::Open(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  MUVLA_CHECK(fd >= 0, "cannot open '{}' for reading: {}", path, std::strerror(errno));
  struct stat st;
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    MUVLA_FAIL("cannot stat '{}': {}", path, std::strerror(err));
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    MUVLA_FAIL("cannot map '{}': not a regular file", path);
  }
  std::shared_ptr<MappedFile> file(new MappedFile());
  file->size_ = size_t(st.st_size);
  if (file->size_ > 0) {
    void* p = ::mmap(nullptr, file->size_, PROT_READ, MAP_PRIVATE, fd, 0);
    const int err = errno;
    ::close(fd);
    MUVLA_CHECK(p != MAP_FAILED, "cannot map '{}' ({} bytes): {}{}", path, file->size_,
                std::strerror(err),
                err == ENOMEM ? " (too many mappings? see sysctl vm.max_map_count)" : "");
    file->data_ = static_cast<const uint8_t*>(p);
  } else {
    ::close(fd);
  }
  return file;
}

MappedFile::~MappedFile() {
  if (data_ != nullptr) ::munmap(const_cast<uint8_t*>(data_), size_);
}

void WriteFileAtomic(const std::string& path, const std::string& bytes) {
  WriteFileAtomic(path, bytes.data(), bytes.size());
}

void WriteFileAtomic(const std::string& path, const void* data, size_t size) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  MUVLA_CHECK(fd >= 0, "cannot create '{}' (writing '{}'): {}", tmp, path, std::strerror(errno));

  // write everything, retrying on short writes and EINTR
  const char* p = static_cast<const char*>(data);
  size_t left = size;
  while (left > 0) {
    ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      MUVLA_FAIL("write to '{}' failed after {} of {} bytes: {}", tmp, size - left, size,
                 std::strerror(err));
    }
    p += n;
    left -= size_t(n);
  }
  if (::fsync(fd) != 0) {
    int err = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    MUVLA_FAIL("fsync of '{}' failed: {}", tmp, std::strerror(err));
  }
  if (::close(fd) != 0) {
    int err = errno;
    ::unlink(tmp.c_str());
    MUVLA_FAIL("close of '{}' failed: {}", tmp, std::strerror(err));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    int err = errno;
    ::unlink(tmp.c_str());
    MUVLA_FAIL("rename '{}' -> '{}' failed: {}", tmp, path, std::strerror(err));
  }
}

bool FileExists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

void MakeDirs(const std::string& path) {
  if (path.empty()) return;
  std::error_code ec;
  fs::create_directories(path, ec);
  MUVLA_CHECK(!ec && fs::is_directory(path), "cannot create directory '{}': {}", path,
              ec ? ec.message() : std::string("a file of that name exists"));
}

static bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::vector<std::string> ListFiles(const std::string& dir, const std::string& suffix) {
  std::error_code ec;
  MUVLA_CHECK(fs::is_directory(dir, ec), "'{}' is not a directory", dir);
  std::vector<std::string> out;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file()) continue;
    std::string p = entry.path().string();
    if (EndsWith(p, suffix)) out.push_back(p);
  }
  MUVLA_CHECK(!ec, "cannot list '{}': {}", dir, ec.message());
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::string> ListFilesRecursive(const std::string& dir, const std::string& suffix) {
  std::error_code ec;
  MUVLA_CHECK(fs::is_directory(dir, ec), "'{}' is not a directory", dir);
  std::vector<std::string> out;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    if (!it->is_regular_file()) continue;
    std::string p = it->path().string();
    if (EndsWith(p, suffix)) out.push_back(p);
  }
  MUVLA_CHECK(!ec, "cannot list '{}': {}", dir, ec.message());
  std::sort(out.begin(), out.end());
  return out;
}

// ---------------------------------------------------------------------------------------------
// SHA-256 (FIPS 180-4 section 6.2)

namespace {

constexpr uint32_t kSha256K[64] = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
    0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
    0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
    0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
    0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
    0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
    0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};

inline uint32_t Rotr(uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }

}  // namespace

void Sha256Hasher::Update(const void* bytes, size_t size) {
  const uint8_t* data = static_cast<const uint8_t*>(bytes);
  total_ += size;
  while (size > 0) {
    size_t take = std::min(size, size_t(64) - fill_);
    std::memcpy(block_ + fill_, data, take);
    fill_ += take;
    data += take;
    size -= take;
    if (fill_ == 64) {
      Compress(block_);
      fill_ = 0;
    }
  }
}

std::string Sha256Hasher::HexDigest() {
  // padding: 0x80, zeros, then the message length in bits as a big-endian uint64
  uint64_t bits = total_ * 8;
  uint8_t pad[72] = {0x80};
  size_t pad_len = (fill_ < 56) ? 56 - fill_ : 120 - fill_;
  for (int i = 0; i < 8; ++i) pad[pad_len + i] = uint8_t(bits >> (56 - 8 * i));
  Update(pad, pad_len + 8);
  static const char* kHex = "0123456789abcdef";
  std::string out;
  for (uint32_t v : h_) {
    for (int i = 7; i >= 0; --i) out += kHex[(v >> (4 * i)) & 0xf];
  }
  return out;
}

void Sha256Hasher::Compress(const uint8_t* p) {
  uint32_t w[64];
  for (int i = 0; i < 16; ++i) {
    w[i] = uint32_t(p[4 * i]) << 24 | uint32_t(p[4 * i + 1]) << 16 | uint32_t(p[4 * i + 2]) << 8 |
           uint32_t(p[4 * i + 3]);
  }
  for (int i = 16; i < 64; ++i) {
    uint32_t s0 = Rotr(w[i - 15], 7) ^ Rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
    uint32_t s1 = Rotr(w[i - 2], 17) ^ Rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
    w[i] = w[i - 16] + s0 + w[i - 7] + s1;
  }
  uint32_t a = h_[0], b = h_[1], c = h_[2], d = h_[3];
  uint32_t e = h_[4], f = h_[5], g = h_[6], h = h_[7];
  for (int i = 0; i < 64; ++i) {
    uint32_t s1 = Rotr(e, 6) ^ Rotr(e, 11) ^ Rotr(e, 25);
    uint32_t ch = (e & f) ^ (~e & g);
    uint32_t t1 = h + s1 + ch + kSha256K[i] + w[i];
    uint32_t s0 = Rotr(a, 2) ^ Rotr(a, 13) ^ Rotr(a, 22);
    uint32_t maj = (a & b) ^ (a & c) ^ (b & c);
    uint32_t t2 = s0 + maj;
    h = g;
    g = f;
    f = e;
    e = d + t1;
    d = c;
    c = b;
    b = a;
    a = t1 + t2;
  }
  h_[0] += a;
  h_[1] += b;
  h_[2] += c;
  h_[3] += d;
  h_[4] += e;
  h_[5] += f;
  h_[6] += g;
  h_[7] += h;
}

std::string Sha256(const std::string& bytes) {
  Sha256Hasher s;
  s.Update(bytes.data(), bytes.size());
  return s.HexDigest();
}

std::string Sha256File(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  MUVLA_CHECK(in.good(), "cannot open '{}' for hashing: {}", path, std::strerror(errno));
  Sha256Hasher s;
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), std::streamsize(buf.size()));
    std::streamsize n = in.gcount();
    if (n > 0) s.Update(buf.data(), size_t(n));
  }
  MUVLA_CHECK(!in.bad(), "error while reading '{}' for hashing", path);
  return s.HexDigest();
}

}  // namespace muvla::core
