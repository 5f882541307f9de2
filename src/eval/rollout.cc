#include "eval/rollout.h"

#include <algorithm>
#include <condition_variable>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>

#include "core/error.h"
#include "core/process.h"

namespace muvla::eval {

namespace {

// A fixed pool of worker threads running one job at a time: Start(envs, fn) hands fn(env) for
// every env of the list to the workers (env on worker env % size()) and returns; Wait() returns
// when all are done. Run = Start + Wait. Without workers (threads = 1 and not asynchronous) the
// calls happen inline in Start, on the calling thread. Exceptions are rethrown by Wait, the
// lowest list entry's first, so errors do not depend on thread timing.
class EnvPool {
 public:
  EnvPool(int threads, bool asynchronous) : threads_(std::max(1, threads)) {
    if (threads_ == 1 && !asynchronous) return;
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

  // `envs` and `fn` must stay alive and unchanged until Wait() returns.
  void Start(const std::vector<int>& envs, const std::function<void(int)>& fn) {
    errors_.assign(envs.size(), nullptr);
    if (envs.empty()) return;
    if (workers_.empty()) {
      for (size_t i = 0; i < envs.size(); ++i) Call(envs, fn, i);
      return;
    }
    std::lock_guard<std::mutex> lock(mu_);
    envs_ = &envs;
    fn_ = &fn;
    pending_ = threads_;
    ++generation_;
    wake_.notify_all();
  }

  void Wait() {
    if (!workers_.empty()) {
      std::unique_lock<std::mutex> lock(mu_);
      done_.wait(lock, [this] { return pending_ == 0; });
      envs_ = nullptr;
      fn_ = nullptr;
    }
    for (const std::exception_ptr& e : errors_) {
      if (e) std::rethrow_exception(e);
    }
  }

  void Run(const std::vector<int>& envs, const std::function<void(int)>& fn) {
    Start(envs, fn);
    Wait();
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
  const bool pipelined = RolloutPipelines(config.pipeline, num_envs);
  const int threads = RolloutEnvThreads(config.env_threads, num_envs, pipelined);

  // What a slot does next: be answered by the policy, be stepped with its action, start its
  // next episode (its seed is assigned), or nothing (no seed left).
  enum class Next { kAct, kStep, kReset, kIdle };
  struct Slot {
    std::unique_ptr<sim::Task> task;
    core::Observation obs;
    sim::StepResult result;
    EpisodeRecord record;
    core::Action action{};
    Next next = Next::kIdle;
    int parity = 0;  // pipelined: answered in the phases of this parity
  };
  std::vector<Slot> slots(num_envs);
  for (Slot& s : slots) s.task = sim::MakeTask(config.task, config.params);
  policy->Reset(num_envs);
  EnvPool pool(threads, pipelined);

  // assigns the next seed to a slot (calling thread, so in a fixed order)
  size_t next_seed = 0;
  auto assign = [&](Slot& s) {
    if (next_seed >= seeds.size()) {
      s.next = Next::kIdle;
      return;
    }
    s.record = EpisodeRecord{};
    s.record.index = int(next_seed);
    s.record.seed = seeds[next_seed++];
    s.next = Next::kReset;
  };
  // the workers' job for a slot: its step or its reset
  const std::function<void(int)> work = [&](int env) {
    Slot& s = slots[env];
    if (s.next == Next::kStep) {
      s.result = s.task->Step(s.action);
    } else {
      s.obs = s.task->Reset(s.record.seed);
    }
  };
  // the policy answers `envs` (calling thread)
  std::vector<PolicyInput> inputs;
  auto act = [&](const std::vector<int>& envs) {
    if (envs.empty()) return;
    inputs.clear();
    for (int env : envs) inputs.push_back({env, &slots[env].obs, slots[env].task.get()});
    const std::vector<core::Action> actions = policy->Act(inputs);
    MUVLA_CHECK(actions.size() == inputs.size(), "policy '{}' returned {} actions for {} inputs",
                policy->name(), actions.size(), inputs.size());
    for (size_t i = 0; i < envs.size(); ++i) {
      slots[envs[i]].action = actions[i];
      slots[envs[i]].next = Next::kStep;
    }
  };
  // bookkeeping of finished jobs (calling thread): episodes started, in the order their seeds
  // were assigned, then steps in slot order
  std::vector<int> started;
  auto finish = [&](const std::vector<int>& jobs, int phase) {
    started.clear();
    for (int env : jobs)
      if (slots[env].next == Next::kReset) started.push_back(env);
    std::sort(started.begin(), started.end(), [&](int a, int b) {
      return slots[a].record.index < slots[b].record.index;
    });
    for (int env : started) {
      policy->BeginEpisode(env);
      Slot& s = slots[env];
      s.next = Next::kAct;
      if (!pipelined) continue;
      // the new episode joins the smaller of the two groups (the next phase's on a tie)
      int size[2] = {0, 0};
      for (const Slot& o : slots)
        if (&o != &s && (o.next == Next::kAct || o.next == Next::kStep)) ++size[o.parity];
      const int soon = (phase + 1) % 2;
      s.parity = size[1 - soon] < size[soon] ? 1 - soon : soon;
    }
    for (int env : jobs) {
      Slot& s = slots[env];
      if (s.next != Next::kStep) continue;
      sim::StepResult& r = s.result;
      if (on_step) on_step(env, s.record.index, s.obs, s.action, r);
      s.record.length = s.task->elapsed_steps();
      s.record.episode_return += r.reward;
      if (r.success && s.record.first_success < 0) s.record.first_success = s.record.length;
      s.obs = std::move(r.observation);
      s.next = Next::kAct;
      if (s.task->done()) {
        s.record.success_once = s.task->success_once();
        s.record.info = s.task->episode_info();
        s.record.outcome = s.task->episode_outcome();
        records.push_back(s.record);
        if (on_episode) on_episode(s.record);
        assign(s);
      }
    }
  };
  auto slots_where = [&](auto&& pred, std::vector<int>* out) {
    out->clear();
    for (int env = 0; env < num_envs; ++env)
      if (pred(slots[env])) out->push_back(env);
  };

  // every slot starts an episode, in slot order
  std::vector<int> acting, jobs;
  // (the groups by slot parity: finish's balancing is for the episodes that follow)
  for (int env = 0; env < num_envs; ++env) assign(slots[env]);
  slots_where([](const Slot& s) { return s.next == Next::kReset; }, &jobs);
  pool.Run(jobs, work);
  finish(jobs, 0);
  for (int env = 0; env < num_envs; ++env) slots[env].parity = pipelined ? env % 2 : 0;

  if (!pipelined) {
    // answer every running slot, step them all in parallel, then start the finished ones' next
    // episodes
    while (true) {
      slots_where([](const Slot& s) { return s.next == Next::kAct; }, &acting);
      if (acting.empty()) break;
      act(acting);
      pool.Run(acting, work);
      finish(acting, 0);
      slots_where([](const Slot& s) { return s.next == Next::kReset; }, &jobs);
      pool.Run(jobs, work);
      finish(jobs, 0);
    }
  } else {
    // phase k: the policy answers the slots of parity k % 2 on this thread while the workers
    // step the slots it answered in phase k - 1 and start the episodes that follow finished ones
    for (int phase = 1;; ++phase) {
      const int parity = phase % 2;
      slots_where([](const Slot& s) { return s.next == Next::kStep || s.next == Next::kReset; },
                  &jobs);
      slots_where([&](const Slot& s) { return s.next == Next::kAct && s.parity == parity; },
                  &acting);
      if (jobs.empty() && acting.empty()) {
        if (std::all_of(slots.begin(), slots.end(),
                        [](const Slot& s) { return s.next == Next::kIdle; }))
          break;
        continue;
      }
      pool.Start(jobs, work);
      try {
        act(acting);
      } catch (...) {
        try {
          pool.Wait();
        } catch (...) {
        }
        throw;
      }
      pool.Wait();
      finish(jobs, phase);
    }
  }
  std::sort(records.begin(), records.end(),
            [](const EpisodeRecord& a, const EpisodeRecord& b) { return a.index < b.index; });
  return records;
}

int RolloutEnvThreads(int env_threads, int num_envs, bool pipelined) {
  int threads = env_threads;
  if (threads == 0) threads = pipelined ? std::max(1, core::Cores() / 2) : core::Cores();
  return std::max(1, std::min(threads, num_envs));
}

int RolloutForwardThreads(int requested, int env_threads, int num_envs, bool pipeline) {
  if (requested > 0) return requested;
  if (!RolloutPipelines(pipeline, num_envs)) return core::Cores();
  return std::max(1, core::Cores() - RolloutEnvThreads(env_threads, num_envs, true));
}

}  // namespace muvla::eval
