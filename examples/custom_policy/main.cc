// A custom C++ policy on muvla's benchmark: the scripted expert's action, slowed down to a
// fraction of its speed and with the gripper command kept, as an example of eval::Policy
// (docs/ARCHITECTURE.md, "Adding things"). Usage: custom_policy [TASK] [EPISODES] [SPEED]
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "eval/benchmark.h"
#include "eval/policy.h"
#include "sim/task.h"

namespace {

class SlowExpert final : public muvla::eval::Policy {
 public:
  explicit SlowExpert(float speed) : speed_(speed) {}
  std::string name() const override { return "slow-expert"; }
  void Reset(int num_envs) override {}
  void BeginEpisode(int env) override {}
  std::vector<muvla::core::Action> Act(const std::vector<muvla::eval::PolicyInput>& inputs) override {
    std::vector<muvla::core::Action> out;
    for (const muvla::eval::PolicyInput& in : inputs) {
      muvla::core::Action a = in.task->ExpertAction();  // privileged: the simulator's state
      for (int i = 0; i < 6; ++i) a[size_t(i)] *= speed_;  // translation and rotation, not the gripper
      out.push_back(a);
    }
    return out;
  }

 private:
  float speed_;
};

}  // namespace

int main(int argc, char** argv) {
  muvla::eval::BenchmarkConfig config;
  config.tasks = {argc > 1 ? argv[1] : "RememberColor5-VLA-v0"};
  config.episodes = argc > 2 ? std::atoi(argv[2]) : 5;
  config.progress = false;
  SlowExpert policy(argc > 3 ? float(std::atof(argv[3])) : 0.8f);
  try {
    const nlohmann::json doc = muvla::eval::RunBenchmark(config, &policy);
    std::printf("%s success_rate %.3f over %d episodes\n", config.tasks[0].c_str(),
                doc["tasks"][config.tasks[0]]["success_rate"].get<double>(), config.episodes);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "custom_policy: %s\n", e.what());
    return 1;
  }
  return 0;
}
