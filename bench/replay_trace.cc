// Replays the executed actions of a `muvla eval --trace` CSV in fresh environments (same task,
// same seed) and reports, per episode, whether the replay reaches success and how fast the arm
// is moving at its closest approach to the target: the arm's max joint speed (rad/s) against
// the static threshold (sim/panda.h kStaticQvel). With `--zero-rotation` the rotation actions
// a3…a5 are replaced by 0, to test whether residual rotation is what keeps an arm that reached
// its target from counting as static (docs/RESULTS.md, session 14).
//
//   replay_trace STEPS.csv [--zero-rotation] [--zero-after-close D]
//
// --zero-after-close D: once the TCP is within D m of the target, every action is 0 (a policy
// that stops when it arrives). The replay is open loop, so it matches the traced episode only
// while the actions are unchanged (checked: the unmodified replay must reproduce each
// episode's success).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "sim/panda.h"
#include "sim/task.h"
#include "sim/tasks/common/cue_recall.h"

using namespace muvla;

struct Row {
  core::Action a{};
  int success = 0;
};

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: replay_trace STEPS.csv [--zero-rotation] [--zero-after-close D]\n");
    return 2;
  }
  bool zero_rot = false;
  double zero_after = -1;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--zero-rotation") zero_rot = true;
    else if (a == "--zero-after-close" && i + 1 < argc) zero_after = std::stod(argv[++i]);
    else { std::fprintf(stderr, "unknown argument %s\n", a.c_str()); return 2; }
  }
  std::ifstream in(argv[1]);
  if (!in) { std::fprintf(stderr, "cannot read %s\n", argv[1]); return 1; }
  std::string line;
  std::getline(in, line);  // header
  std::string task_name;
  std::map<std::pair<int, uint64_t>, std::vector<Row>> episodes;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    if (f.size() != 21) { std::fprintf(stderr, "bad row: %s\n", line.c_str()); return 1; }
    task_name = f[0];
    Row r;
    for (int k = 0; k < 7; ++k) r.a[k] = std::stof(f[12 + k]);
    r.success = std::stoi(f[20]);
    episodes[{std::stoi(f[1]), std::stoull(f[2])}].push_back(r);
  }
  auto task = sim::MakeTask(task_name, {{"render", 0}});
  auto* cue = dynamic_cast<sim::CueRecallTask*>(task.get());
  if (!cue) { std::fprintf(stderr, "%s is not a cue-recall task\n", task_name.c_str()); return 1; }
  int n = 0, traced_success = 0, replay_success = 0, mismatches = 0;
  double qvel_at_close_sum = 0;
  for (const auto& [key, rows] : episodes) {
    task->Reset(key.second);
    const auto info = task->episode_info();
    bool success = false, zeroing = false;
    double best = 1e9, qvel_at_best = 0;
    for (const Row& r : rows) {
      core::Action a = r.a;
      if (zero_rot) a[3] = a[4] = a[5] = 0;
      if (zeroing) a = {};
      const sim::StepResult s = task->Step(a);
      success = success || s.success;
      const auto& p = s.observation.proprio;
      const double d = std::sqrt(std::pow(p[0] - info.at("goal_x"), 2) +
                                 std::pow(p[1] - info.at("goal_y"), 2) +
                                 std::pow(p[2] - info.at("goal_z"), 2));
      const double q = sim::ArmMaxQvel(cue->data(), cue->panda());
      if (s.observation.phase == "act" && d < best) { best = d; qvel_at_best = q; }
      if (zero_after > 0 && s.observation.phase == "act" && d <= zero_after) zeroing = true;
    }
    bool traced = false;
    for (const Row& r : rows) traced = traced || r.success;
    ++n;
    traced_success += traced;
    replay_success += success;
    qvel_at_close_sum += qvel_at_best;
    if (!zero_rot && zero_after < 0 && traced != success) ++mismatches;
    std::printf("episode %3d  traced %d  replay %d  closest %.3f m  arm speed there %.3f rad/s\n",
                key.first, int(traced), int(success), best, qvel_at_best);
  }
  std::printf("episodes %d  traced SR %.3f  replay SR %.3f  mean arm speed at closest %.3f rad/s "
              "(static <= %.2f)%s\n", n, double(traced_success) / n, double(replay_success) / n,
              qvel_at_close_sum / n, sim::kStaticQvel,
              mismatches ? "  (unmodified replay differs from the trace!)" : "");
  return 0;
}
