// A JSON file read whole: errors name the file (missing, unreadable, or not valid JSON). And
// typed, range-checked reads of one field of a JSON object, whose errors name the field.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

namespace muvla::core {

nlohmann::json ReadJsonFile(const std::string& path);

namespace detail {
// "{source}: field '{key}' must be {want}, got {value} (a {type})"
[[noreturn]] void JsonFieldTypeError(const std::string& source, const std::string& key,
                                     const char* want, const nlohmann::json& got);
// "{source}: field '{key}' = {value} is out of range [lo, hi]"
[[noreturn]] void JsonFieldRangeError(const std::string& source, const std::string& key,
                                      const nlohmann::json& got, const std::string& range);
}  // namespace detail

// Reads j[key] into `v` when the field is present (else leaves `v`). The field's JSON type must
// be v's: a boolean; an integer within v's range (never truncated, never a float or a string);
// a number within v's range; a string; an array of strings. Anything else is an Error naming `source` and `key`.
template <class T>
void ReadJsonField(const nlohmann::json& j, const std::string& key, T& v, const std::string& source) {
  const auto it = j.find(key);
  if (it == j.end()) return;
  const nlohmann::json& x = *it;
  if constexpr (std::is_same_v<T, bool>) {
    if (!x.is_boolean()) detail::JsonFieldTypeError(source, key, "a boolean", x);
    v = x.get<bool>();
  } else if constexpr (std::is_integral_v<T>) {
    using L = std::numeric_limits<T>;
    const auto range = [] { return "[" + std::to_string(L::min()) + ", " + std::to_string(L::max()) + "]"; };
    if (x.is_number_unsigned()) {
      const uint64_t u = x.get<uint64_t>();
      if (u > uint64_t(L::max())) detail::JsonFieldRangeError(source, key, x, range());
      v = T(u);
    } else if (x.is_number_integer()) {
      const int64_t s = x.get<int64_t>();
      if ((s < 0 && (!L::is_signed || s < int64_t(L::min()))) ||
          (s > 0 && uint64_t(s) > uint64_t(L::max())))
        detail::JsonFieldRangeError(source, key, x, range());
      v = T(s);
    } else {
      detail::JsonFieldTypeError(source, key, "an integer", x);
    }
  } else if constexpr (std::is_floating_point_v<T>) {
    if (!x.is_number()) detail::JsonFieldTypeError(source, key, "a number", x);
    const double d = x.get<double>();
    if (!(std::fabs(d) <= double(std::numeric_limits<T>::max())))  // 1e74 in a float: not inf
      detail::JsonFieldRangeError(source, key, x,
                                  "for a " + std::to_string(sizeof(T) * 8) + "-bit float");
    v = T(d);
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!x.is_string()) detail::JsonFieldTypeError(source, key, "a string", x);
    v = x.get<std::string>();
  } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
    if (!x.is_array()) detail::JsonFieldTypeError(source, key, "an array of strings", x);
    std::vector<std::string> out;
    for (const nlohmann::json& e : x) {
      if (!e.is_string()) detail::JsonFieldTypeError(source, key, "an array of strings", x);
      out.push_back(e.get<std::string>());
    }
    v = std::move(out);
  } else {
    static_assert(sizeof(T) == 0, "ReadJsonField: unsupported field type");
  }
}

}  // namespace muvla::core
