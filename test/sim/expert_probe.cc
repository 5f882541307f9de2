// expert_probe TASK [EPISODES] [FIRST_SEED] [key=value ...]: success_once of the scripted
// expert without rendering, with the failing seeds (a tuning tool; `muvla eval --policy expert`
// is the measurement of record).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "sim/task.h"
#include "sim/tasks/common/cue_recall.h"
#include "sim/tasks/common/tabletop_task.h"
#include "sim/task_util.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: expert_probe TASK [EPISODES] [FIRST_SEED] [key=value ...]\n");
    return 2;
  }
  const int episodes = argc > 2 ? std::atoi(argv[2]) : 100;
  const unsigned long long first = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 4242424242ULL;
  std::vector<std::string> kv = {"render=0"};
  for (int i = 4; i < argc; ++i) kv.push_back(argv[i]);
  auto task = muvla::sim::MakeTask(argv[1], muvla::sim::ParseTaskParams(kv));
  int ok = 0;
  double len = 0;
  std::string failed;
  for (int i = 0; i < episodes; ++i) {
    task->Reset(first + i);
    int first_success = -1;
    while (!task->done()) {
      const auto act = task->ExpertAction();
      const auto r = task->Step(act);
      if (std::getenv("PROBE_TRACE") && i == 0) {
        const auto& p = r.observation.proprio;
        std::printf("t=%2d %-6s s=%d tcp=(%+.3f %+.3f %+.3f) yaw=%+.2f g=%.3f a=(%+.2f %+.2f %+.2f %+.2f %+.2f %+.2f %+.2f)\n",
                    task->elapsed_steps(), r.observation.phase.c_str(), int(r.success), p[0], p[1],
                    p[2], p[5], p[6], act[0], act[1], act[2], act[3], act[4], act[5], act[6]);
        if (auto* t = dynamic_cast<const muvla::sim::TabletopTask*>(task.get())) {
          const char* obj = std::getenv("PROBE_OBJECT");  // which object to print (default 0)
          const auto o = t->ObjectPos(obj ? std::atoi(obj) : 0);
          const mjData* d = t->data();
          std::printf("      obj=(%+.3f %+.3f %+.3f) q=(%.2f %.2f %.2f %.2f %.2f %.2f %.2f) qvel_max=%.2f ncon=%d\n", o[0], o[1], o[2], d->qpos[0], d->qpos[1], d->qpos[2], d->qpos[3], d->qpos[4], d->qpos[5], d->qpos[6],
                      [&] { double m = 0; for (int j = 0; j < t->model()->nv; ++j) m = std::max(m, std::abs(d->qvel[j])); return m; }(), d->ncon);
        }
      }
      if (r.success && first_success < 0) first_success = task->elapsed_steps();
    }
    len += first_success;
    int warnings = 0;
    if (auto* t = dynamic_cast<const muvla::sim::TabletopTask*>(task.get())) warnings = t->mujoco_warnings();
    if (auto* t = dynamic_cast<const muvla::sim::CueRecallTask*>(task.get())) warnings = t->mujoco_warnings();
    if (warnings > 0) std::printf("seed %llu: %d MuJoCo warnings\n", first + i, warnings);
    if (task->success_once()) {
      ++ok;
    } else {
      failed += " " + std::to_string(first + i);
    }
  }
  std::printf("%s: %d/%d (mean first success step %.1f) failed:%s\n", argv[1], ok, episodes,
              len / episodes, failed.c_str());
  return 0;
}
