// Checked file I/O. Every write is atomic: data goes to "<path>.tmp.<pid>" and is renamed over
// the destination only once it is complete, so a crash never leaves a half-written file.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace muvla::core {

std::string ReadFile(const std::string& path);             // throws Error naming the path
void WriteFileAtomic(const std::string& path, const std::string& bytes);
void WriteFileAtomic(const std::string& path, const void* data, size_t size);
bool FileExists(const std::string& path);
void MakeDirs(const std::string& path);                       // mkdir -p
// Full paths of the regular files directly in `dir` whose name ends with `suffix`, sorted.
std::vector<std::string> ListFiles(const std::string& dir, const std::string& suffix);
// As ListFiles, but descends into subdirectories; sorted by full path.
std::vector<std::string> ListFilesRecursive(const std::string& dir, const std::string& suffix);
// Hex SHA-256 of a file's contents (checkpoint hashes in results).
std::string Sha256File(const std::string& path);
std::string Sha256(const std::string& bytes);

}  // namespace muvla::core
