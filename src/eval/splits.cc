#include "eval/splits.h"

#include <algorithm>
#include <cctype>

#include "core/error.h"
#include "sim/task.h"

namespace muvla::eval {

namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::vector<std::string> WithSuffix(const std::vector<std::string>& names) {
  std::vector<std::string> ids;
  for (const std::string& n : names) ids.push_back(n + "-VLA-v0");
  return ids;
}

std::vector<std::string> SplitComma(const std::string& s) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (start <= s.size()) {
    const size_t comma = s.find(',', start);
    std::string part =
        s.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    while (!part.empty() && std::isspace((unsigned char)part.back())) part.pop_back();
    while (!part.empty() && std::isspace((unsigned char)part.front())) part.erase(part.begin());
    if (!part.empty()) parts.push_back(part);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return parts;
}

}  // namespace

const std::vector<TableSplit>& TableSplits() {
  static const std::vector<TableSplit> kSplits = {
      {"train", "Training tasks (in-distribution)",
       WithSuffix({"ShellGamePush", "InterceptMedium", "TakeItBack", "RememberColor5",
                   "RememberShapeAndColor3x3"})},
      {"matched", "Held-out, matched memory semantics",
       WithSuffix({"ShellGameTouch", "ShellGamePick", "InterceptSlow", "InterceptFast",
                   "InterceptGrabSlow", "InterceptGrabMedium", "InterceptGrabFast",
                   "RememberColor3", "RememberColor9", "RememberShapeAndColor3x2",
                   "RememberShapeAndColor5x3"})},
      {"novel", "Held-out, novel memory semantics",
       WithSuffix({"RememberShape3", "RememberShape5", "RememberShape9", "RotateLenientPos",
                   "RotateLenientPosNeg", "RotateStrictPos", "RotateStrictPosNeg"})},
  };
  return kSplits;
}

bool IsSplitName(const std::string& name) {
  const std::string key = Lower(name);
  return key == "train" || key == "matched" || key == "novel" || key == "all";
}

std::vector<std::string> SplitTasks(const std::string& split) {
  const std::string key = Lower(split);
  std::vector<std::string> ids;
  for (const TableSplit& s : TableSplits()) {
    if (key == "all" || key == s.id) ids.insert(ids.end(), s.tasks.begin(), s.tasks.end());
  }
  MUVLA_CHECK(!ids.empty(), "unknown split '{}'; valid splits: train, matched, novel, all", split);
  return ids;
}

namespace {
const char* const kSuites[] = {"Spatial", "Object", "Goal", "Long"};
constexpr int kTasksPerSuite = 10;
}  // namespace

bool IsSuiteName(const std::string& name) {
  const std::string key = Lower(name);
  if (key == "libero") return true;
  for (const char* suite : kSuites) {
    if (key == "libero-" + Lower(suite)) return true;
  }
  return false;
}

std::vector<std::string> SuiteTasks(const std::string& suite) {
  const std::string key = Lower(suite);
  std::vector<std::string> ids;
  for (const char* name : kSuites) {
    if (key != "libero" && key != "libero-" + Lower(name)) continue;
    for (int i = 0; i < kTasksPerSuite; ++i) {
      ids.push_back("Libero" + std::string(name) + std::to_string(i) + "-v0");
    }
  }
  MUVLA_CHECK(!ids.empty(),
              "unknown suite '{}'; valid suites: libero-spatial, libero-object, libero-goal, "
              "libero-long, libero",
              suite);
  return ids;
}

std::string SplitOfTask(const std::string& task) {
  const std::string key = Lower(task);
  for (const TableSplit& s : TableSplits()) {
    for (const std::string& t : s.tasks) {
      if (Lower(t) == key) return s.id;
    }
  }
  return "";
}

std::string DisplayName(const std::string& task) {
  for (const char* suffix : {"-VLA-v0", "-v0"}) {
    const std::string sfx = suffix;
    if (task.size() > sfx.size() && task.compare(task.size() - sfx.size(), sfx.size(), sfx) == 0)
      return task.substr(0, task.size() - sfx.size());
  }
  return task;
}

std::vector<std::string> ResolveTaskList(const std::vector<std::string>& args) {
  std::vector<std::string> wanted;
  for (const std::string& arg : args) {
    for (const std::string& part : SplitComma(arg)) {
      if (IsSplitName(part)) {
        for (const std::string& t : SplitTasks(part)) wanted.push_back(t);
      } else if (IsSuiteName(part)) {
        for (const std::string& t : SuiteTasks(part)) wanted.push_back(t);
      } else {
        wanted.push_back(sim::FindTask(part).name);  // unknown id -> Error with the valid ids
      }
    }
  }
  MUVLA_CHECK(!wanted.empty(), "no tasks given: pass --tasks train|matched|novel|all|libero[-spatial|-object|-goal|-long]|NAME,NAME...");
  std::vector<std::string> ids, missing;
  for (const std::string& t : wanted) {
    bool registered = false;
    std::string canonical;
    for (const sim::TaskEntry& e : sim::Registry()) {
      if (Lower(e.name) == Lower(t)) {
        registered = true;
        canonical = e.name;
        break;
      }
    }
    if (!registered) {
      if (std::find(missing.begin(), missing.end(), t) == missing.end()) missing.push_back(t);
      continue;
    }
    if (std::find(ids.begin(), ids.end(), canonical) == ids.end()) ids.push_back(canonical);
  }
  if (!missing.empty()) {
    std::string list;
    for (const std::string& m : missing) list += (list.empty() ? "" : ", ") + m;
    MUVLA_FAIL(
        "{} task(s) of the requested split(s) are not in the task registry yet: {} "
        "(`muvla tasks` lists the registered ones)",
        missing.size(), list);
  }
  return ids;
}

}  // namespace muvla::eval
