#include "cli/run_config.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "core/config.h"
#include "core/error.h"
#include "core/files.h"

namespace muvla::cli {

namespace {

// Inserts `value_text` (a TOML value) at the dotted `key` of `table`.
void ApplyOverride(toml::table& table, const std::string& assignment, const std::string& source) {
  const size_t eq = assignment.find('=');
  MUVLA_CHECK(eq != std::string::npos && eq > 0,
              "--set '{}': expected key=value, e.g. train.tbptt_k=8", assignment);
  const std::string key = assignment.substr(0, eq), value = assignment.substr(eq + 1);
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + value);
  } catch (const toml::parse_error& e) {
    // bare words are strings: --set train.write_rule=ema; anything else must be a TOML value
    const bool bare_word =
        !value.empty() && std::all_of(value.begin(), value.end(), [](unsigned char ch) {
          return std::isalnum(ch) || std::strchr("_-./:+@", ch) != nullptr;
        });
    MUVLA_CHECK(bare_word, "--set '{}': the value is not valid TOML ({}, column {}); quote "
                "strings, e.g. --set 'train.data=[\"dir\"]'", assignment,
                std::string(e.description()), e.source().begin.column > 4 ? e.source().begin.column - 4 : 1);
    parsed = toml::parse("v = \"" + value + "\"");
  }
  toml::table* t = &table;
  size_t start = 0;
  while (true) {
    const size_t dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (dot == std::string::npos) {
      t->insert_or_assign(part, *parsed.get("v"));
      return;
    }
    if (!t->contains(part)) t->insert(part, toml::table{});
    t = t->get(part)->as_table();
    MUVLA_CHECK(t != nullptr, "--set '{}': '{}' is not a table in {}", assignment, part, source);
    start = dot + 1;
  }
}

toml::table ParseFile(const std::string& path) {
  try {
    return toml::parse(core::ReadFile(path), path);
  } catch (const toml::parse_error& e) {
    MUVLA_FAIL("{}:{}:{}: TOML parse error: {}", path, e.source().begin.line,
               e.source().begin.column, std::string(e.description()));
  }
}

// Recursively copies `over` onto `base` (tables merge, values replace).
void Merge(toml::table& base, const toml::table& over) {
  for (const auto& [key, node] : over) {
    const toml::table* sub = node.as_table();
    toml::table* dst = base.get(key) ? base.get(key)->as_table() : nullptr;
    if (sub && dst) {
      Merge(*dst, *sub);
    } else {
      base.insert_or_assign(key, node);
    }
  }
}

// Loads a run file; "[run] base = 'other.toml'" (relative to the file) is loaded first and
// overridden by this file.
toml::table LoadWithBase(const std::string& path, int depth) {
  MUVLA_CHECK(depth < 8, "{}: run-file 'base' chain is deeper than 8 (a cycle?)", path);
  toml::table table = ParseFile(path);
  const toml::node* base = table.at_path("run.base").node();
  if (!base) return table;
  const auto* name = base->as_string();
  MUVLA_CHECK(name, "{}: run.base must be a string (a file name)", path);
  const std::string base_path =
      (std::filesystem::path(path).parent_path() / name->get()).string();
  toml::table merged = LoadWithBase(base_path, depth + 1);
  Merge(merged, table);
  merged.at_path("run").as_table()->erase("base");
  return merged;
}

}  // namespace

RunConfig LoadRunConfig(const std::string& path, const std::vector<std::string>& overrides) {
  toml::table table = LoadWithBase(path, 0);
  for (const std::string& o : overrides) ApplyOverride(table, o, path);
  std::ostringstream os;
  os << table;
  // a value's error names the file, and the --set assignments that may have put it there
  std::string source = path;
  if (!overrides.empty())
    source += fmt::format(" (with --set {})", fmt::join(overrides, ", --set "));
  core::Config cfg = core::Config::Parse(os.str(), source);
  RunConfig rc;
  rc.source = path;
  rc.name = cfg.GetString("run.name", std::filesystem::path(path).stem().string());
  cfg.GetString("run.description", "");
  rc.model = model::ModelConfig::FromConfig(cfg, model::ModelConfig());
  rc.train = train::TrainConfig::FromConfig(cfg, train::TrainConfig());
  cfg.CheckAllKeysUsed();
  return rc;
}

std::string RunConfigJson(const RunConfig& rc) {
  nlohmann::ordered_json j;
  j["source"] = rc.source;
  j["name"] = rc.name;
  j["model"] = nlohmann::json::parse(rc.model.ToJson());
  j["train"] = nlohmann::json::parse(rc.train.ToJson());
  return j.dump(2);
}

void PrintResolvedConfig(const RunConfig& rc, size_t episodes, int64_t steps) {
  std::printf("run %s (%s): %zu episodes, %lld steps in the pool\n", rc.name.c_str(),
              rc.source.c_str(), episodes, (long long)steps);
  for (const char* section : {"model", "train"}) {
    auto j = nlohmann::ordered_json::parse(std::string(section) == std::string("model")
                                               ? rc.model.ToJson()
                                               : rc.train.ToJson());
    for (auto it = j.begin(); it != j.end(); ++it)
      std::printf("  %-6s %-20s %s\n", section, it.key().c_str(), it.value().dump().c_str());
  }
  std::fflush(stdout);
}

}  // namespace muvla::cli
