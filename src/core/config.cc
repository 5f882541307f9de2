// TOML run files through toml++. Keys are dotted paths ("model.width" = key "width" in table
// [model]). Every getter records its key, so CheckAllKeysUsed can list typos.
#include "core/config.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "core/files.h"

namespace muvla::core {

namespace {

const char* NodeTypeName(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table:
      return "table";
    case toml::node_type::array:
      return "array";
    case toml::node_type::string:
      return "string";
    case toml::node_type::integer:
      return "integer";
    case toml::node_type::floating_point:
      return "float";
    case toml::node_type::boolean:
      return "boolean";
    case toml::node_type::date:
      return "date";
    case toml::node_type::time:
      return "time";
    case toml::node_type::date_time:
      return "date-time";
    default:
      return "none";
  }
}

// Collects the dotted paths of every leaf (non-table value) under `table`.
void CollectLeaves(const toml::table& table, const std::string& prefix,
                   std::vector<std::string>* out) {
  for (const auto& [key, node] : table) {
    std::string path =
        prefix.empty() ? std::string(key.str()) : prefix + "." + std::string(key.str());
    if (const toml::table* sub = node.as_table()) {
      CollectLeaves(*sub, path, out);
    } else {
      out->push_back(path);
    }
  }
}

}  // namespace

Config Config::Load(const std::string& path) { return Parse(ReadFile(path), path); }

Config Config::Parse(const std::string& text, const std::string& source) {
  Config config;
  config.source_ = source;
  try {
    config.table_ = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    MUVLA_FAIL("{}:{}:{}: TOML parse error: {}", source, where.line, where.column,
               std::string(e.description()));
  }
  return config;
}

const toml::node* Config::Find(const std::string& dotted_key) const {
  used_.insert(dotted_key);
  return Lookup(dotted_key);
}

const toml::node* Config::Lookup(const std::string& dotted_key) const {
  const toml::table* table = &table_;
  size_t start = 0;
  while (true) {
    size_t dot = dotted_key.find('.', start);
    std::string part =
        dotted_key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    const toml::node* node = table->get(part);
    if (node == nullptr) return nullptr;
    if (dot == std::string::npos) return node;
    table = node->as_table();
    if (table == nullptr) {
      MUVLA_FAIL("{}: key '{}': '{}' is a {}, not a table", source_, dotted_key,
                 dotted_key.substr(0, dot), NodeTypeName(*node));
    }
    start = dot + 1;
  }
}

bool Config::Has(const std::string& key) const { return Lookup(key) != nullptr; }

double Config::GetDouble(const std::string& key, double fallback) const {
  const toml::node* node = Find(key);
  if (node == nullptr) return fallback;
  if (auto v = node->value_exact<double>()) {
    // TOML has inf and nan; no muvla setting means either (found by fuzz/run_config_fuzz.cc)
    MUVLA_CHECK(std::isfinite(*v), "{}: key '{}' = {} is not a finite number", source_, key, *v);
    return *v;
  }
  if (auto v = node->value_exact<int64_t>()) return double(*v);
  MUVLA_FAIL("{}: key '{}' must be a number, got a {}", source_, key, NodeTypeName(*node));
}

float Config::GetFloat(const std::string& key, float fallback) const {
  const double v = GetDouble(key, fallback);
  MUVLA_CHECK(std::fabs(v) <= double(std::numeric_limits<float>::max()),
              "{}: key '{}' = {} is out of range for a 32-bit float (|v| <= {:g})", source_, key, v,
              std::numeric_limits<float>::max());
  return float(v);
}

int64_t Config::GetInt(const std::string& key, int64_t fallback) const {
  const toml::node* node = Find(key);
  if (node == nullptr) return fallback;
  if (auto v = node->value_exact<int64_t>()) return *v;
  MUVLA_FAIL("{}: key '{}' must be an integer, got a {}", source_, key, NodeTypeName(*node));
}

int64_t Config::CheckRange(const std::string& key, int64_t v, int64_t lo, int64_t hi) const {
  MUVLA_CHECK(v >= lo && v <= hi, "{}: key '{}' = {} is out of range [{}, {}]", source_, key, v,
              lo, hi);
  return v;
}

bool Config::GetBool(const std::string& key, bool fallback) const {
  const toml::node* node = Find(key);
  if (node == nullptr) return fallback;
  if (auto v = node->value_exact<bool>()) return *v;
  MUVLA_FAIL("{}: key '{}' must be a boolean (true/false), got a {}", source_, key,
             NodeTypeName(*node));
}

std::string Config::GetString(const std::string& key, const std::string& fallback) const {
  const toml::node* node = Find(key);
  if (node == nullptr) return fallback;
  if (auto v = node->value_exact<std::string>()) return *v;
  MUVLA_FAIL("{}: key '{}' must be a string, got a {}", source_, key, NodeTypeName(*node));
}

std::vector<std::string> Config::GetStrings(const std::string& key,
                                            const std::vector<std::string>& fallback) const {
  const toml::node* node = Find(key);
  if (node == nullptr) return fallback;
  const toml::array* array = node->as_array();
  MUVLA_CHECK(array != nullptr, "{}: key '{}' must be an array of strings, got a {}", source_, key,
              NodeTypeName(*node));
  std::vector<std::string> out;
  for (size_t i = 0; i < array->size(); ++i) {
    auto v = (*array)[i].value_exact<std::string>();
    MUVLA_CHECK(v.has_value(), "{}: key '{}' element {} must be a string, got a {}", source_, key,
                i, NodeTypeName((*array)[i]));
    out.push_back(*v);
  }
  return out;
}

void Config::CheckAllKeysUsed() const {
  std::vector<std::string> leaves;
  CollectLeaves(table_, "", &leaves);
  std::vector<std::string> unknown;
  for (const std::string& leaf : leaves) {
    // a leaf counts as used when it, or a table above it, was asked for
    bool used = used_.count(leaf) > 0;
    for (size_t dot = leaf.find('.'); !used && dot != std::string::npos;
         dot = leaf.find('.', dot + 1)) {
      used = used_.count(leaf.substr(0, dot)) > 0;
    }
    if (!used) unknown.push_back(leaf);
  }
  if (unknown.empty()) return;
  std::string list;
  for (const std::string& k : unknown) list += (list.empty() ? "" : ", ") + k;
  MUVLA_FAIL("{}: unknown key{} {} (misspelt, or not used by this command)", source_,
             unknown.size() > 1 ? "s" : "", list);
}

}  // namespace muvla::core
