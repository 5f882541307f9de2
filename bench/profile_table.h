// Self time per op name from a libtorch profiler chrome trace (shared by profile_forward and
// profile_train): an event's duration less that of the events nested directly in it ("X"
// events of one thread, sorted by start).
#pragma once

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace muvla::bench {

struct OpRow {
  std::string name;
  double self_us = 0;
  int calls = 0;
};

struct OpTable {
  std::vector<OpRow> rows;  // by self time, largest first
  double total_self_us = 0;
  int total_calls = 0;
  // time inside top-level autograd nodes (names ending in "Backward0", "Backward1", ...), with
  // what nests in them: the backward pass
  double backward_us = 0;
};

inline bool IsBackwardNode(const std::string& name) {
  const auto p = name.rfind("Backward");
  return p != std::string::npos && p + 8 < name.size() &&
         std::all_of(name.begin() + p + 8, name.end(), [](char c) { return c >= '0' && c <= '9'; });
}

inline OpTable SelfTimes(const std::string& trace_path) {
  std::ifstream f(trace_path);
  const nlohmann::json j = nlohmann::json::parse(f);
  struct Ev { double ts, dur; std::string name; };
  std::vector<Ev> evs;
  for (const auto& e : j) {
    if (e.value("ph", "") != "X") continue;
    evs.push_back({e["ts"].get<double>(), e["dur"].get<double>(), e["name"].get<std::string>()});
  }
  std::sort(evs.begin(), evs.end(), [](const Ev& a, const Ev& b) {
    return a.ts != b.ts ? a.ts < b.ts : a.dur > b.dur;
  });
  OpTable t;
  std::map<std::string, std::pair<double, int>> self;  // name -> (self us, calls)
  std::vector<size_t> stack;
  std::vector<double> child(evs.size(), 0.0);
  auto close = [&](size_t k) { self[evs[k].name].first += evs[k].dur - child[k]; };
  int in_backward = 0;  // depth of the open backward nodes
  std::vector<bool> is_bw(evs.size(), false);
  for (size_t k = 0; k < evs.size(); ++k) {
    while (!stack.empty() && evs[stack.back()].ts + evs[stack.back()].dur <= evs[k].ts) {
      if (is_bw[stack.back()]) --in_backward;
      close(stack.back());
      stack.pop_back();
    }
    if (!stack.empty()) child[stack.back()] += evs[k].dur;
    self[evs[k].name].second += 1;
    if (IsBackwardNode(evs[k].name)) {
      if (in_backward == 0) t.backward_us += evs[k].dur;
      is_bw[k] = true;
      ++in_backward;
    }
    stack.push_back(k);
  }
  while (!stack.empty()) { close(stack.back()); stack.pop_back(); }
  for (const auto& [name, v] : self) t.rows.push_back({name, v.first, v.second});
  std::sort(t.rows.begin(), t.rows.end(),
            [](const OpRow& a, const OpRow& b) { return a.self_us > b.self_us; });
  for (const OpRow& r : t.rows) { t.total_self_us += r.self_us; t.total_calls += r.calls; }
  return t;
}

// The `top` rows per unit ("q" a query, "step" a training step) of `units` units profiled over
// `profiled_us` of wall time, then the time outside any op.
inline void PrintOpTable(const OpTable& t, double profiled_us, int units, const char* unit,
                         size_t top = 30) {
  std::printf("%-40s %9s/%s %8s %8s\n", "op", "self ms", unit, "share", "calls");
  for (size_t i = 0; i < t.rows.size() && i < top; ++i)
    std::printf("%-40s %10.3f %7.1f%% %8.1f\n", t.rows[i].name.c_str(),
                t.rows[i].self_us / 1000.0 / units, 100.0 * t.rows[i].self_us / profiled_us,
                double(t.rows[i].calls) / units);
  std::printf("%-40s %10.3f %7.1f%%\n", "(outside any op)",
              (profiled_us - t.total_self_us) / 1000.0 / units,
              100.0 * (profiled_us - t.total_self_us) / profiled_us);
}

}  // namespace muvla::bench
