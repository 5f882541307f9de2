// TOML run files (toml++). A Config wraps one parsed table and records which keys were read,
// so unknown keys (typos) are reported with their path instead of being silently ignored.
#pragma once

#include <cstdint>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include <toml++/toml.h>

namespace muvla::core {

class Config {
 public:
  static Config Load(const std::string& path);        // parse error -> Error with line:column
  static Config Parse(const std::string& text, const std::string& source);

  // Typed getters with defaults. A present key of the wrong type -> Error naming key and type;
  // GetDouble refuses inf and nan.
  double GetDouble(const std::string& key, double fallback) const;
  // GetDouble for a 32-bit float field: a value beyond its range (e.g. 1e74) -> Error, not inf.
  float GetFloat(const std::string& key, float fallback) const;
  int64_t GetInt(const std::string& key, int64_t fallback) const;
  // An integer that must fit T (int, uint64_t, ...): out of range -> Error naming the key, the
  // value and T's range (a TOML integer is 64-bit signed, so e.g. 4294967300 never wraps to 4).
  template <class T>
  T GetInteger(const std::string& key, T fallback) const {
    if (!Has(key)) return fallback;
    return T(CheckRange(key, GetInt(key, 0), int64_t(std::numeric_limits<T>::min()),
                        std::numeric_limits<T>::max() > uint64_t(INT64_MAX)
                            ? INT64_MAX
                            : int64_t(std::numeric_limits<T>::max())));
  }
  bool GetBool(const std::string& key, bool fallback) const;
  std::string GetString(const std::string& key, const std::string& fallback) const;
  std::vector<std::string> GetStrings(const std::string& key,
                                      const std::vector<std::string>& fallback) const;
  // Whether the key (or table) is present. Asking does not count as a use for CheckAllKeysUsed:
  // a key only tested for, never read, is still reported.
  bool Has(const std::string& key) const;
  // Throws Error listing every key present in the file that no getter asked for.
  void CheckAllKeysUsed() const;
  const std::string& source() const { return source_; }

 private:
  // Find marks the key as used; Lookup does not.
  const toml::node* Find(const std::string& dotted_key) const;
  const toml::node* Lookup(const std::string& dotted_key) const;
  int64_t CheckRange(const std::string& key, int64_t v, int64_t lo, int64_t hi) const;
  toml::table table_;
  std::string source_;
  mutable std::set<std::string> used_;
};

}  // namespace muvla::core
