#include "cli/release_manifest.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "core/error.h"
#include "core/json_file.h"

namespace muvla::cli {

namespace {

// A field's value as an error shows it: its JSON, cut to a line.
std::string Shown(const nlohmann::json& v) {
  std::string s = v.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  return s.size() > 60 ? s.substr(0, 57) + "..." : s;
}

// Where a value sits: "<source>: run '<name>'" and its field path ("files.config.json.sha256").
struct At {
  std::string run;    // "<source>: run '<name>'"
  std::string field;  // dotted path inside the run entry

  At operator/(const std::string& key) const { return {run, field.empty() ? key : field + "." + key}; }
  [[noreturn]] void Fail(const char* want, const nlohmann::json& got) const {
    MUVLA_FAIL("{}: field '{}' must be {}, got {}", run, field, want, Shown(got));
  }
};

const nlohmann::json& Need(const nlohmann::json& object, const std::string& key, const At& at) {
  const auto it = object.find(key);
  MUVLA_CHECK(it != object.end(), "{}: lacks '{}'", at.run, (at / key).field);
  return *it;
}

void Object(const nlohmann::json& v, const At& at) {
  if (!v.is_object()) at.Fail("an object", v);
}

void String(const nlohmann::json& v, const At& at) {
  if (!v.is_string()) at.Fail("a string", v);
}

void Boolean(const nlohmann::json& v, const At& at) {
  if (!v.is_boolean()) at.Fail("a boolean", v);
}

void Strings(const nlohmann::json& v, const At& at) {
  if (!v.is_array()) at.Fail("an array of strings", v);
  for (const nlohmann::json& e : v)
    if (!e.is_string()) at.Fail("an array of strings", v);
}

void Plain(const nlohmann::json& v, const At& at) {
  if (!v.is_string() || !IsPlainName(v.get<std::string>()))
    at.Fail("a plain name (no '/', not '.' or '..')", v);
}

void Hex64(const nlohmann::json& v, const At& at) {
  const auto hex = [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); };
  bool ok = v.is_string() && v.get_ref<const std::string&>().size() == 64;
  if (ok)
    for (char c : v.get_ref<const std::string&>()) ok = ok && hex(c);
  if (!ok) at.Fail("a sha256 (64 lowercase hex digits)", v);
}

void Count(const nlohmann::json& v, const At& at) {
  const bool ok = v.is_number_unsigned()
                      ? v.get<uint64_t>() <= uint64_t(std::numeric_limits<int64_t>::max())
                      : v.is_number_integer() && v.get<int64_t>() >= 0;
  if (!ok) at.Fail("an integer >= 0", v);
}

void Number(const nlohmann::json& v, const At& at) {
  if (!v.is_number() || !std::isfinite(v.get<double>())) at.Fail("a number", v);
}

void Rate(const nlohmann::json& v, const At& at) {
  if (!v.is_number() || !(v.get<double>() >= 0 && v.get<double>() <= 1))
    at.Fail("a number in [0, 1]", v);
}

// "<preset>/<condition>": two plain names.
bool IsRunKey(const std::string& key) {
  const size_t slash = key.find('/');
  return slash != std::string::npos && IsPlainName(key.substr(0, slash)) &&
         IsPlainName(key.substr(slash + 1));
}

void CheckSignals(const nlohmann::json& v, const At& at) {
  Object(v, at);
  for (const char* kind : {"perception", "answer"}) Strings(Need(v, kind, at), at / kind);
}

void CheckEntry(const std::string& key, const nlohmann::json& e, const std::string& source) {
  const At at{fmt::format("{}: run '{}'", source, key), ""};
  MUVLA_CHECK(IsRunKey(key), "{}: run key '{}' is not <preset>/<condition> (two plain names)",
              source, key);
  MUVLA_CHECK(e.is_object(), "{}: the entry is {}, not an object", at.run, Shown(e));

  for (const char* k : {"preset", "condition"}) Plain(Need(e, k, at), at / k);
  const std::string own = e["preset"].get<std::string>() + "/" + e["condition"].get<std::string>();
  MUVLA_CHECK(own == key, "{}: preset/condition say '{}', the key says '{}'", at.run, own, key);

  const nlohmann::json& files = Need(e, "files", at);
  Object(files, at / "files");
  MUVLA_CHECK(files.contains("model.safetensors"), "{}: lists no model.safetensors", at.run);
  for (auto f = files.begin(); f != files.end(); ++f) {
    const At fa = at / "files" / f.key();
    MUVLA_CHECK(IsPlainName(f.key()), "{}: file name '{}' is not a plain name", at.run, f.key());
    Object(f.value(), fa);
    Hex64(Need(f.value(), "sha256", fa), fa / "sha256");
    Count(Need(f.value(), "bytes", fa), fa / "bytes");
  }

  const nlohmann::json& init = Need(e, "init", at);
  if (!init.is_null()) {
    Object(init, at / "init");
    const nlohmann::json& name = Need(init, "name", at / "init");
    if (!name.is_string() || !IsRunKey(name.get<std::string>()))
      (at / "init" / "name").Fail("a run key <preset>/<condition>", name);
    Hex64(Need(init, "model_sha256", at / "init"), at / "init" / "model_sha256");
  }

  const nlohmann::json& results = Need(e, "results", at);
  if (!results.is_null()) {
    const At ra = at / "results";
    Object(results, ra);
    if (results.contains("file")) Plain(results["file"], ra / "file");
    Count(Need(results, "episodes_per_task", ra), ra / "episodes_per_task");
    const nlohmann::json& success = Need(results, "success", ra);
    Object(success, ra / "success");
    for (auto t = success.begin(); t != success.end(); ++t) Rate(t.value(), ra / "success" / t.key());
    Rate(Need(results, "mean_success_rate", ra), ra / "mean_success_rate");
    for (const char* k : {"eval_mode", "protocol"})
      if (results.contains(k)) String(results[k], ra / k);
    if (results.contains("chunk")) Count(results["chunk"], ra / "chunk");
  }

  const nlohmann::json& data = Need(e, "data", at);
  Object(data, at / "data");
  Strings(Need(data, "tasks", at / "data"), at / "data" / "tasks");
  Object(Need(data, "collect", at / "data"), at / "data" / "collect");

  const nlohmann::json& training = Need(e, "training", at);
  Object(training, at / "training");
  Count(Need(training, "steps", at / "training"), at / "training" / "steps");
  for (auto t = training.begin(); t != training.end(); ++t) Number(t.value(), at / "training" / t.key());

  const nlohmann::json& aux = Need(e, "auxiliary", at);
  Object(aux, at / "auxiliary");
  for (const char* k : {"run", "chain"}) CheckSignals(Need(aux, k, at / "auxiliary"), at / "auxiliary" / k);

  for (const char* k : {"command", "train_command", "commit"})
    if (e.contains(k)) String(e[k], at / k);
  if (e.contains("commits")) Strings(e["commits"], at / "commits");
  if (e.contains("dirty")) Boolean(e["dirty"], at / "dirty");
  if (e.contains("bytes")) Count(e["bytes"], at / "bytes");
}

}  // namespace

bool IsPlainName(const std::string& name) {
  return !name.empty() && name != "." && name != ".." &&
         name.find_first_of(std::string("/\0", 2)) == std::string::npos;
}

nlohmann::json EmptyReleaseManifest() {
  return {{"format", kManifestFormat},
          {"format_version", kManifestVersion},
          {"runs", nlohmann::json::object()}};
}

void CheckReleaseManifest(const nlohmann::json& m, const std::string& source) {
  MUVLA_CHECK(m.is_object() && m.contains("format") && m["format"] == kManifestFormat,
              "{}: not a release manifest (format '{}' expected)", source, kManifestFormat);
  int version = 0;
  core::ReadJsonField(m, "format_version", version, source);
  MUVLA_CHECK(version == kManifestVersion, "{}: format_version {} (this muvla reads {})", source,
              version, kManifestVersion);
  MUVLA_CHECK(m.contains("runs") && m["runs"].is_object(),
              "{}: 'runs' must be an object of run entries", source);
  for (auto it = m["runs"].begin(); it != m["runs"].end(); ++it)
    CheckEntry(it.key(), it.value(), source);
}

nlohmann::json LoadReleaseManifest(const std::string& path) {
  nlohmann::json m = core::ReadJsonFile(path);
  CheckReleaseManifest(m, path);
  return m;
}

std::string FormatReleaseList(const nlohmann::json& runs) {
  std::string out;
  for (auto it = runs.begin(); it != runs.end(); ++it) {
    const nlohmann::json& e = it.value();
    std::string scores = "not evaluated";
    if (!e["results"].is_null()) {
      scores.clear();
      for (auto t = e["results"]["success"].begin(); t != e["results"]["success"].end(); ++t)
        scores += fmt::format("{}{} {:.2f}", scores.empty() ? "" : ", ", t.key(),
                              t.value().get<double>());
      scores += fmt::format(" ({} episodes)", e["results"]["episodes_per_task"].get<int64_t>());
    }
    std::string signals;
    for (const char* kind : {"perception", "answer"}) {
      std::vector<std::string> names;
      for (const nlohmann::json& k : e["auxiliary"]["chain"][kind]) {
        const std::string n = k.get<std::string>();
        names.push_back(n.substr(0, n.find("_loss_weight")));
      }
      if (!names.empty())
        signals += fmt::format("{}{} {}", signals.empty() ? "" : "; ", kind, fmt::join(names, "+"));
    }
    out += fmt::format("{:<28} step {:<6} {} [privileged: {}]\n", it.key(),
                       e["training"]["steps"].get<int64_t>(), scores,
                       signals.empty() ? "none" : signals);
  }
  return out;
}

}  // namespace muvla::cli
