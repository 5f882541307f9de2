// Simulator throughput: environment steps per second on one thread, with both 128×128 cameras
// rendered (the observation a policy gets) and physics-only, split into physics and rendering
// time per step by the task's own timers.
//
//   LP_NUM_THREADS=1 ./build/bin/bench_sim            # one core: llvmpipe without helper threads
//   ./build/bin/bench_sim --benchmark_filter=Color3
//
// Counters: steps_per_s (wall), physics_ms and render_ms per env step (an env step = IK +
// 5 substeps + kinematics, then one observation = 2 camera renders + read-back).
#include <string>

#include <benchmark/benchmark.h>

#include "sim/task.h"
#include "sim/tasks/common/cue_recall.h"
#include "sim/tasks/common/tabletop_task.h"

namespace {

void StepTask(benchmark::State& state, const std::string& name, bool render) {
  auto task = muvla::sim::MakeTask(name, {{"render", render ? 1.0 : 0.0}});
  // the two MuJoCo base classes (cue-recall tasks, spatial-memory TabletopTask) keep timers
  auto* cue = dynamic_cast<muvla::sim::CueRecallTask*>(task.get());
  auto* tab = dynamic_cast<muvla::sim::TabletopTask*>(task.get());
  auto physics_s = [&] { return cue ? cue->physics_seconds() : tab->physics_seconds(); };
  auto render_s = [&] { return cue ? cue->render_seconds() : tab->render_seconds(); };
  uint64_t seed = 0;
  task->Reset(seed);
  const double physics0 = physics_s(), render0 = render_s();
  int64_t steps = 0;
  for (auto _ : state) {
    if (task->done()) task->Reset(++seed);
    benchmark::DoNotOptimize(task->Step(task->ExpertAction()));
    ++steps;
  }
  state.counters["steps_per_s"] = benchmark::Counter(double(steps), benchmark::Counter::kIsRate);
  state.counters["physics_ms"] = 1e3 * (physics_s() - physics0) / double(steps);
  state.counters["render_ms"] = 1e3 * (render_s() - render0) / double(steps);
}

void RegisterAll() {
  for (const char* name : {"RememberColor3-VLA-v0", "RememberColor9-VLA-v0",
                           "RememberShape9-VLA-v0", "RememberShapeAndColor5x3-VLA-v0",
                           "ShellGamePush-VLA-v0", "InterceptMedium-VLA-v0",
                           "RotateStrictPos-VLA-v0", "TakeItBack-VLA-v0"}) {
    const std::string n = name;
    benchmark::RegisterBenchmark(("StepWithCameras/" + n).c_str(),
                                 [n](benchmark::State& s) { StepTask(s, n, true); })
        ->Unit(benchmark::kMillisecond)->MinTime(2.0);
    benchmark::RegisterBenchmark(("StepPhysicsOnly/" + n).c_str(),
                                 [n](benchmark::State& s) { StepTask(s, n, false); })
        ->Unit(benchmark::kMillisecond)->MinTime(1.0);
  }
}

}  // namespace

int main(int argc, char** argv) {
  RegisterAll();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
