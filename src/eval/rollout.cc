#include "eval/rollout.h"

#include <algorithm>
#include <condition_variable>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>

#include "core/error.h"

namespace muvla::eval {

namespace {

// A fixed pool of worker threads running one job at a time: Run(envs, fn) calls fn(env) for
// every env of the list, env on worker env % size(), and returns when all are done. With one
// worker the calls happen inline on the calling thread. Exceptions are rethrown by Run, the
// lowest env's first, so errors do not depend on thread timing.
class EnvPool {
 public:
  explicit EnvPool(int threads) : threads_(std::max(1, threads)) {
    if (threads_ == 1) return;
    for (int w = 0; w < threads_; ++w) workers_.emplace_back([this, w] { Work(w); });
  }
  ~EnvPool() {
    if (workers_.empty()) return;
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    wake_.notify_all();
    for (std::thread& t : workers_) t.join();
  }
  EnvPool(const EnvPool&) = delete;
  EnvPool& operator=(const EnvPool&) = delete;

  void Run(const std::vector<int>& envs, const std::function<void(int)>& fn) {
    if (envs.empty()) return;
    errors_.assign(envs.size(), nullptr);
    if (workers_.empty()) {
      for (size_t i = 0; i < envs.size(); ++i) Call(envs, fn, i);
    } else {
      std::unique_lock<std::mutex> lock(mu_);
      envs_ = &envs;
      fn_ = &fn;
      pending_ = threads_;
      ++generation_;
      wake_.notify_all();
      done_.wait(lock, [this] { return pending_ == 0; });
      envs_ = nullptr;
      fn_ = nullptr;
    }
    for (const std::exception_ptr& e : errors_) {
      if (e) std::rethrow_exception(e);
    }
  }

 private:
  void Call(const std::vector<int>& envs, const std::function<void(int)>& fn, size_t i) {
    try {
      fn(envs[i]);
    } catch (...) {
      errors_[i] = std::current_exception();
    }
  }

  void Work(int w) {
    uint64_t seen = 0;
    while (true) {
      const std::vector<int>* envs;
      const std::function<void(int)>* fn;
      {
        std::unique_lock<std::mutex> lock(mu_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        envs = envs_;
        fn = fn_;
      }
      for (size_t i = 0; i < envs->size(); ++i) {
        if ((*envs)[i] % threads_ == w) Call(*envs, *fn, i);
      }
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (--pending_ == 0) done_.notify_one();
      }
    }
  }

  const int threads_;
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable wake_, done_;
  uint64_t generation_ = 0;
  int pending_ = 0;
  bool stop_ = false;
  const std::vector<int>* envs_ = nullptr;
  const std::function<void(int)>* fn_ = nullptr;
  std::vector<std::exception_ptr> errors_;  // one per job entry, written by its worker only
};

}  // namespace

std::vector<EpisodeRecord> RunEpisodes(const RolloutConfig& config, Policy* policy,
                                       const std::vector<uint64_t>& seeds,
                                       const StepObserver& on_step,
                                       const EpisodeObserver& on_episode) {
  MUVLA_CHECK(policy != nullptr, "RunEpisodes: no policy");
  MUVLA_CHECK(config.num_envs >= 1, "RunEpisodes: num_envs {} < 1", config.num_envs);
  MUVLA_CHECK(config.env_threads >= 0, "RunEpisodes: env_threads {} < 0", config.env_threads);
  const int num_envs = std::min<int>(config.num_envs, std::max<size_t>(1, seeds.size()));
  std::vector<EpisodeRecord> records;
  if (seeds.empty()) return records;
  int threads = config.env_threads;
  if (threads == 0) threads = std::max(1, int(std::thread::hardware_concurrency()));
  threads = std::min(threads, num_envs);

  struct Slot {
    std::unique_ptr<sim::Task> task;
    core::Observation obs;
    sim::StepResult result;
    EpisodeRecord record;
    bool active = false;
  };
  std::vector<Slot> slots(num_envs);
  for (Slot& s : slots) s.task = sim::MakeTask(config.task, config.params);
  policy->Reset(num_envs);
  EnvPool pool(threads);

  // assigns the next seeds to `envs` in slot order (calling thread), then resets them in
  // parallel; slots left without a seed become inactive
  size_t next = 0;
  std::vector<int> starting;
  auto start = [&](const std::vector<int>& envs) {
    starting.clear();
    for (int env : envs) {
      Slot& s = slots[env];
      s.active = false;
      if (next >= seeds.size()) continue;
      s.record = EpisodeRecord{};
      s.record.index = int(next);
      s.record.seed = seeds[next++];
      starting.push_back(env);
    }
    pool.Run(starting,
             [&](int env) { slots[env].obs = slots[env].task->Reset(slots[env].record.seed); });
    for (int env : starting) {
      policy->BeginEpisode(env);
      slots[env].active = true;
    }
  };
  std::vector<int> all(num_envs);
  for (int env = 0; env < num_envs; ++env) all[env] = env;
  start(all);

  std::vector<PolicyInput> inputs;
  std::vector<int> stepping, finished;
  while (true) {
    inputs.clear();
    stepping.clear();
    for (int env = 0; env < num_envs; ++env) {
      if (!slots[env].active) continue;
      inputs.push_back({env, &slots[env].obs, slots[env].task.get()});
      stepping.push_back(env);
    }
    if (inputs.empty()) break;
    const std::vector<core::Action> actions = policy->Act(inputs);
    MUVLA_CHECK(actions.size() == inputs.size(), "policy '{}' returned {} actions for {} inputs",
                policy->name(), actions.size(), inputs.size());

    // step every running environment in parallel; inputs[i].env == stepping[i]
    std::vector<const core::Action*> action_of(num_envs, nullptr);
    for (size_t i = 0; i < inputs.size(); ++i) action_of[stepping[i]] = &actions[i];
    pool.Run(stepping,
             [&](int env) { slots[env].result = slots[env].task->Step(*action_of[env]); });

    // bookkeeping in slot order on this thread
    finished.clear();
    for (int env : stepping) {
      Slot& s = slots[env];
      sim::StepResult& r = s.result;
      if (on_step) on_step(env, s.record.index, s.obs, *action_of[env], r);
      s.record.length = s.task->elapsed_steps();
      s.record.episode_return += r.reward;
      if (r.success && s.record.first_success < 0) s.record.first_success = s.record.length;
      s.obs = std::move(r.observation);
      if (s.task->done()) {
        s.record.success_once = s.task->success_once();
        s.record.info = s.task->episode_info();
        s.record.outcome = s.task->episode_outcome();
        records.push_back(s.record);
        if (on_episode) on_episode(s.record);
        finished.push_back(env);
      }
    }
    start(finished);
  }
  std::sort(records.begin(), records.end(),
            [](const EpisodeRecord& a, const EpisodeRecord& b) { return a.index < b.index; });
  return records;
}

}  // namespace muvla::eval
