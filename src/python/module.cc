// muvla._muvla: the Python bindings (pybind11). The package python/muvla/__init__.py re-exports
// them and adapts Python policies; docs/PYTHON.md is the user's page.
//
//   tasks(), splits(), resolve_tasks(spec)       the registry and the table's splits
//   make(task, **params) -> Env                  Gymnasium's Env conventions, no gymnasium
//   load_policy(run, chunk, hard_goal, threads, compute)  a trained checkpoint as a Policy
//   reference_policy(name, seed)                 expert | random | zero
//   _evaluate(policy, ...)                       the benchmark protocol (eval::RunBenchmark)
//
// Observations are dicts: {"images": {camera: H×W×3 uint8}, "proprio": (7,) float32,
// "instruction": str, "step": int, "phase": str}. An Env's images are handed to NumPy without a
// copy (the pixel buffer moves into the array's owner). Errors in muvla raise muvla.Error (a
// RuntimeError) with the C++ message; bad arguments from Python raise ValueError or TypeError
// naming the argument.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/observation.h"
#include "core/process.h"
#include "eval/benchmark.h"
#include "eval/policies.h"
#include "eval/rollout.h"
#include "eval/splits.h"
#include "eval/vla_policy.h"
#include "sim/task.h"
#include "sim/task_util.h"
#include "train/checkpoint.h"

namespace py = pybind11;

namespace muvla::python {

namespace {

// ---------------------------------------------------------------------------------------------
// JSON -> Python (results documents, configs): through the json module, exact for every value a
// results document holds.
py::object ToPython(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

py::dict ToDict(const std::map<std::string, double>& m) {
  py::dict d;
  for (const auto& [k, v] : m) d[py::str(k)] = v;
  return d;
}

// ---------------------------------------------------------------------------------------------
// Observations

// The image's pixels moved into the array's owner: no copy.
py::array_t<uint8_t> ImageArray(core::Image&& image) {
  auto* pixels = new std::vector<uint8_t>(std::move(image.pixels));
  py::capsule owner(pixels, [](void* p) { delete static_cast<std::vector<uint8_t>*>(p); });
  return py::array_t<uint8_t>({image.height, image.width, image.channels}, pixels->data(), owner);
}

py::dict ObservationDict(core::Observation&& obs) {
  py::dict images;
  for (auto& [name, image] : obs.cameras) images[py::str(name)] = ImageArray(std::move(image));
  py::array_t<float> proprio(core::kProprioDim);
  std::copy(obs.proprio.begin(), obs.proprio.end(), proprio.mutable_data());
  py::dict d;
  d["images"] = images;
  d["proprio"] = proprio;
  d["instruction"] = obs.instruction;
  d["step"] = obs.step;
  d["phase"] = obs.phase;
  return d;
}

// An observation dict from Python (an Env's, or one a robot stack built). `where` names it in
// errors ("obs_batch[2]").
core::Observation ObservationFromDict(const py::handle& h, const std::string& where) {
  if (!py::isinstance<py::dict>(h))
    throw py::type_error(fmt::format("{}: an observation must be a dict, got {}", where,
                                     py::str(py::type::of(h)).cast<std::string>()));
  const py::dict d = py::reinterpret_borrow<py::dict>(h);
  for (const char* key : {"images", "proprio", "instruction"})
    if (!d.contains(key))
      throw py::value_error(fmt::format("{}: the observation has no '{}' (keys: images, proprio, "
                                        "instruction[, step, phase])", where, key));
  core::Observation obs;
  if (!py::isinstance<py::dict>(d["images"]))
    throw py::type_error(fmt::format("{}['images'] must be a dict camera -> H×W×3 uint8 array", where));
  for (const auto& [name, value] : py::reinterpret_borrow<py::dict>(d["images"])) {
    const std::string cam = py::str(name).cast<std::string>();
    const bool is_array = py::isinstance<py::array>(value);
    const py::array a = is_array ? py::reinterpret_borrow<py::array>(value) : py::array();
    if (!is_array || a.dtype().kind() != 'u' || a.itemsize() != 1 || a.ndim() != 3 ||
        a.shape(2) != 3 || a.shape(0) < 1 || a.shape(1) < 1)
      throw py::value_error(fmt::format(
          "{}['images']['{}'] must be an H×W×3 uint8 array, got {}", where, cam,
          (is_array ? py::str("{} {}").format(a.attr("dtype"), a.attr("shape"))
                    : py::str(py::type::of(value)))
              .cast<std::string>()));
    const auto c = py::array_t<uint8_t, py::array::c_style>::ensure(a);
    core::Image image(int(c.shape(0)), int(c.shape(1)), 3);
    std::copy(c.data(), c.data() + image.size(), image.pixels.begin());
    obs.cameras.emplace_back(cam, std::move(image));
  }
  const auto proprio = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(d["proprio"]);
  if (!proprio || proprio.ndim() != 1 || proprio.shape(0) != core::kProprioDim)
    throw py::value_error(fmt::format("{}['proprio'] must be {} numbers", where, core::kProprioDim));
  for (int i = 0; i < core::kProprioDim; ++i) {
    obs.proprio[size_t(i)] = proprio.data()[i];
    if (!std::isfinite(obs.proprio[size_t(i)]))
      throw py::value_error(fmt::format("{}['proprio'][{}] is {} (must be finite)", where, i,
                                        obs.proprio[size_t(i)]));
  }
  obs.instruction = py::str(d["instruction"]).cast<std::string>();
  if (d.contains("step")) obs.step = d["step"].cast<int>();
  if (d.contains("phase")) obs.phase = py::str(d["phase"]).cast<std::string>();
  return obs;
}

core::Action ActionFromValues(const float* v, const std::string& where) {
  core::Action act;
  for (int i = 0; i < core::kActionDim; ++i) {
    act[size_t(i)] = v[i];
    if (!std::isfinite(v[i]) || v[i] < -1 || v[i] > 1)
      throw py::value_error(fmt::format("{}[{}] = {} is not in [-1, 1]", where, i, v[i]));
  }
  return act;
}

core::Action ActionFromPython(const py::handle& h, const std::string& where) {
  const auto a = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(h);
  if (!a || a.ndim() != 1 || a.shape(0) != core::kActionDim)
    throw py::value_error(fmt::format("{}: an action is {} numbers [dx, dy, dz, droll, dpitch, "
                                      "dyaw, gripper] in [-1, 1]", where, core::kActionDim));
  return ActionFromValues(a.data(), where);
}

py::array_t<float> ActionsArray(const std::vector<core::Action>& actions) {
  py::array_t<float> out({py::ssize_t(actions.size()), py::ssize_t(core::kActionDim)});
  float* p = out.mutable_data();
  for (const core::Action& a : actions) p = std::copy(a.begin(), a.end(), p);
  return out;
}

// ---------------------------------------------------------------------------------------------
// Env

py::dict Space(std::vector<py::ssize_t> shape, const char* dtype, double low, double high) {
  py::dict s;
  s["shape"] = py::tuple(py::cast(shape));
  s["dtype"] = dtype;
  s["low"] = low;
  s["high"] = high;
  return s;
}

class Env {
 public:
  Env(const std::string& task, const sim::TaskParams& params)
      : task_(sim::MakeTask(task, params)), seeds_(std::random_device{}()) {}

  const sim::TaskSpec& spec() const { return task_->spec(); }

  py::tuple Reset(const std::optional<uint64_t>& seed) {
    const uint64_t s = seed ? *seed : seeds_();
    core::Observation obs = task_->Reset(s);
    last_ = obs;
    started_ = true;
    py::dict info = ToDict(task_->episode_info());
    info["seed"] = s;
    return py::make_tuple(ObservationDict(std::move(obs)), info);
  }

  py::tuple Step(const py::handle& action) {
    if (!started_) throw py::value_error("step() before reset(): call reset(seed) first");
    if (task_->done())
      throw py::value_error(fmt::format("step() after the episode ended (step {}): call reset()",
                                        task_->elapsed_steps()));
    const core::Action a = ActionFromPython(action, "action");
    sim::StepResult r;
    {
      py::gil_scoped_release release;  // physics and rendering
      r = task_->Step(a);
    }
    last_ = r.observation;
    py::dict info;
    info["success"] = r.success;
    info["success_once"] = task_->success_once();
    info["phase"] = task_->phase();
    info["elapsed_steps"] = task_->elapsed_steps();
    if (task_->done()) {
      info["episode_info"] = ToDict(task_->episode_info());
      info["outcome"] = ToDict(task_->episode_outcome());
    }
    return py::make_tuple(ObservationDict(std::move(r.observation)), r.reward, r.terminated,
                          r.truncated, info);
  }

  // The last observation's cameras side by side (H × W·cameras × 3 uint8).
  py::array_t<uint8_t> Render() const {
    if (!started_) throw py::value_error("render() before reset()");
    int h = 0, w = 0;
    for (const auto& [name, img] : last_.cameras) {
      h = std::max(h, img.height);
      w += img.width;
    }
    core::Image out(h, w, 3);
    int x0 = 0;
    for (const auto& [name, img] : last_.cameras) {
      for (int y = 0; y < img.height; ++y)
        std::copy(img.at(y, 0), img.at(y, 0) + size_t(img.width) * 3, out.at(y, x0));
      x0 += img.width;
    }
    return ImageArray(std::move(out));
  }

  py::array_t<float> ExpertAction() {
    if (!started_ || task_->done()) throw py::value_error("expert_action() needs a running episode");
    const core::Action a = task_->ExpertAction();
    py::array_t<float> out(core::kActionDim);
    std::copy(a.begin(), a.end(), out.mutable_data());
    return out;
  }

  // Task::ObjectPlaces: (places (N, 3) float64, visible (N,) bool); N = 0 for a task with none.
  py::tuple ObjectPlaces() {
    if (!started_) throw py::value_error("object_places() needs reset() first");
    const std::vector<sim::ObjectPlace> places = task_->ObjectPlaces();
    py::array_t<double> pos({py::ssize_t(places.size()), py::ssize_t(3)});
    py::array_t<bool> visible(py::ssize_t(places.size()));
    for (size_t k = 0; k < places.size(); ++k) {
      std::copy(places[k].pos.begin(), places[k].pos.end(), pos.mutable_data(py::ssize_t(k), 0));
      visible.mutable_data()[k] = places[k].visible;
    }
    return py::make_tuple(pos, visible);
  }

  py::dict ObservationSpace() const {
    py::dict images;
    for (const std::string& cam : spec().cameras)
      images[py::str(cam)] = Space({spec().image_size, spec().image_size, 3}, "uint8", 0, 255);
    py::dict s;
    s["images"] = images;
    s["proprio"] = Space({core::kProprioDim}, "float32", -INFINITY, INFINITY);
    s["instruction"] = "str";
    s["step"] = "int";
    s["phase"] = "str";
    return s;
  }

  sim::Task& task() { return *task_; }
  bool started() const { return started_; }

 private:
  std::unique_ptr<sim::Task> task_;
  std::mt19937_64 seeds_;  // reset() without a seed
  core::Observation last_;
  bool started_ = false;
};

// ---------------------------------------------------------------------------------------------
// Policies

class PyPolicy {
 public:
  PyPolicy(std::unique_ptr<eval::Policy> policy, std::string kind, std::string path,
           int threads = 0)
      : policy_(std::move(policy)), kind_(std::move(kind)), path_(std::move(path)),
        threads_(threads) {}

  eval::Policy* get() { return policy_.get(); }
  eval::VlaPolicy* vla() { return dynamic_cast<eval::VlaPolicy*>(policy_.get()); }
  const std::string& kind() const { return kind_; }
  const std::string& path() const { return path_; }
  int threads() const { return threads_; }  // load_policy(threads=...); 0: automatic
  int num_envs() const { return num_envs_; }
  // evaluate() reset the policy to its own slots: the caller's reset(n_envs) no longer holds
  void ForgetSlots() { num_envs_ = 0; }

  void Reset(int num_envs) {
    if (num_envs < 1) throw py::value_error(fmt::format("reset(n_envs={}): n_envs must be >= 1", num_envs));
    py::gil_scoped_release release;
    policy_->Reset(num_envs);
    num_envs_ = num_envs;
  }

  // One query: env slot envs[i] (default i) sees obs_batch[i]; is_first[i] starts its episode
  // (memory to M_init, action queue cleared) before the query.
  py::array_t<float> Act(const py::sequence& obs_batch, const py::object& is_first,
                         const py::object& envs) {
    if (kind_ == "expert")
      throw py::value_error("the expert reads the simulator's state: use it through "
                            "muvla.evaluate, or call Env.expert_action()");
    const size_t n = obs_batch.size();
    if (n == 0) throw py::value_error("act(): obs_batch is empty");
    std::vector<int> slots(n);
    for (size_t i = 0; i < n; ++i) slots[i] = int(i);
    if (!envs.is_none()) {
      const auto e = envs.cast<std::vector<int>>();
      if (e.size() != n)
        throw py::value_error(fmt::format("act(): {} envs for {} observations", e.size(), n));
      slots = e;
    }
    std::vector<bool> first(n, false);
    if (!is_first.is_none()) {
      first = is_first.cast<std::vector<bool>>();
      if (first.size() != n)
        throw py::value_error(fmt::format("act(): {} is_first flags for {} observations", first.size(), n));
    }
    std::vector<core::Observation> obs;
    obs.reserve(n);
    for (size_t i = 0; i < n; ++i)
      obs.push_back(ObservationFromDict(obs_batch[i], fmt::format("obs_batch[{}]", i)));
    // never reset: as many slots as the first query names
    if (num_envs_ == 0) Reset(std::max(1, *std::max_element(slots.begin(), slots.end()) + 1));
    std::vector<bool> seen(size_t(num_envs_), false);
    for (int s : slots) {
      if (s < 0 || s >= num_envs_)
        throw py::value_error(fmt::format("act(): env {} is not a slot of reset(n_envs={})", s, num_envs_));
      if (seen[size_t(s)]) throw py::value_error(fmt::format("act(): env {} appears twice", s));
      seen[size_t(s)] = true;
    }
    std::vector<eval::PolicyInput> inputs;
    for (size_t i = 0; i < n; ++i) inputs.push_back({slots[i], &obs[i], nullptr});
    std::vector<core::Action> actions;
    {
      py::gil_scoped_release release;
      for (size_t i = 0; i < n; ++i)
        if (first[i]) policy_->BeginEpisode(slots[i]);
      actions = policy_->Act(inputs);
    }
    return ActionsArray(actions);
  }

  py::dict State() {
    eval::VlaPolicy* v = RequireVla("state()");
    const eval::VlaPolicyState s = v->State();
    const auto sizes = s.memory.sizes();
    py::array_t<float> memory(std::vector<py::ssize_t>(sizes.begin(), sizes.end()));
    std::copy(s.memory.data_ptr<float>(), s.memory.data_ptr<float>() + s.memory.numel(),
              memory.mutable_data());
    py::list queued, frames;
    for (const auto& q : s.queued) queued.append(ActionsArray(q));
    for (const auto& f : s.first_frames) {
      py::array_t<float> a(py::ssize_t(f.size()));
      std::copy(f.begin(), f.end(), a.mutable_data());
      frames.append(a);
    }
    py::dict d;
    d["memory"] = memory;
    d["queued"] = queued;
    d["first_frames"] = frames;
    return d;
  }

  void SetState(const py::dict& d) {
    eval::VlaPolicy* v = RequireVla("set_state()");
    for (const char* key : {"memory", "queued", "first_frames"})
      if (!d.contains(key))
        throw py::value_error(fmt::format("set_state(): the state has no '{}' (use state()'s dict)", key));
    eval::VlaPolicyState s;
    const auto memory = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(d["memory"]);
    if (!memory) throw py::value_error("set_state(): 'memory' must be a float array");
    std::vector<int64_t> shape(memory.shape(), memory.shape() + memory.ndim());
    s.memory = torch::from_blob(const_cast<float*>(memory.data()), shape, torch::kFloat32).clone();
    for (const py::handle q : py::reinterpret_borrow<py::sequence>(d["queued"])) {
      std::vector<core::Action> actions;
      const auto a = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(q);
      if (!a || (a.size() > 0 && (a.ndim() != 2 || a.shape(1) != core::kActionDim)))
        throw py::value_error("set_state(): each 'queued' entry must be a (k, 7) array");
      for (py::ssize_t r = 0; a.size() > 0 && r < a.shape(0); ++r) {
        core::Action act;
        std::copy(a.data() + r * core::kActionDim, a.data() + (r + 1) * core::kActionDim, act.begin());
        actions.push_back(act);
      }
      s.queued.push_back(actions);
    }
    for (const py::handle f : py::reinterpret_borrow<py::sequence>(d["first_frames"]))
      s.first_frames.push_back(f.cast<std::vector<float>>());
    v->SetState(s);
  }

  py::dict Info() {
    py::dict d;
    d["name"] = policy_->name();
    d["kind"] = kind_;
    if (eval::VlaPolicy* v = vla()) {
      const train::LoadedCheckpoint& ck = v->checkpoint();
      d["path"] = path_;
      d["dir"] = ck.dir;
      d["step"] = ck.step;
      d["weights_sha256"] = ck.weights_sha256;
      d["chunk"] = v->options().chunk_exec;
      d["memory_tokens"] = ck.model_config.memory_tokens;
      d["config"] = ToPython(eval::CheckpointConfigJson(ck));
    }
    return d;
  }

 private:
  eval::VlaPolicy* RequireVla(const char* what) {
    eval::VlaPolicy* v = vla();
    if (v == nullptr) throw py::value_error(fmt::format("{}: the {} policy keeps no state", what, kind_));
    if (num_envs_ == 0) throw py::value_error(fmt::format("{}: call reset(n_envs) first", what));
    return v;
  }

  std::unique_ptr<eval::Policy> policy_;
  std::string kind_;  // "vla" | "expert" | "random" | "zero"
  std::string path_;  // the checkpoint as given
  int threads_ = 0;   // load_policy(threads=...)
  int num_envs_ = 0;
};

// A Python callable as an eval::Policy: fn(obs_batch, is_first, envs) -> (n, 7) actions, and
// reset(n_envs) when the object has it. Called on the benchmark's thread with the GIL taken.
class CallbackPolicy final : public eval::Policy {
 public:
  CallbackPolicy(py::object act, py::object reset, std::string name)
      : act_(std::move(act)), reset_(std::move(reset)), name_(std::move(name)) {}
  ~CallbackPolicy() override {
    py::gil_scoped_acquire gil;
    act_ = py::object();
    reset_ = py::object();
  }
  std::string name() const override { return name_; }
  void Reset(int num_envs) override {
    first_.assign(size_t(num_envs), false);
    if (reset_.is_none()) return;
    py::gil_scoped_acquire gil;
    reset_(num_envs);
  }
  void BeginEpisode(int env) override { first_[size_t(env)] = true; }
  std::vector<core::Action> Act(const std::vector<eval::PolicyInput>& inputs) override {
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();  // Ctrl-C
    py::list obs, first, envs;
    for (const eval::PolicyInput& in : inputs) {
      core::Observation copy = *in.observation;
      obs.append(ObservationDict(std::move(copy)));
      first.append(bool(first_[size_t(in.env)]));
      envs.append(in.env);
      first_[size_t(in.env)] = false;
    }
    const py::object out = act_(obs, first, envs);
    const auto a = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(out);
    if (!a || a.ndim() != 2 || a.shape(0) != py::ssize_t(inputs.size()) || a.shape(1) != core::kActionDim)
      throw py::value_error(fmt::format(
          "policy '{}' returned {} for {} observations; expected a ({}, 7) array", name_,
          py::str(a ? py::str(a.attr("shape")) : py::str(py::type::of(out))).cast<std::string>(),
          inputs.size(), inputs.size()));
    std::vector<core::Action> actions;
    for (size_t i = 0; i < inputs.size(); ++i)
      actions.push_back(ActionFromValues(a.data() + i * core::kActionDim,
                                         fmt::format("policy '{}' action {}", name_, i)));
    return actions;
  }

 private:
  py::object act_, reset_;
  std::string name_;
  std::vector<bool> first_;
};

// torch's intra-op thread count for a scope; the caller's setting comes back after, on a throw
// too.
class ScopedTorchThreads {
 public:
  explicit ScopedTorchThreads(int threads) : before_(torch::get_num_threads()) {
    torch::set_num_threads(threads);
  }
  ~ScopedTorchThreads() { torch::set_num_threads(before_); }
  ScopedTorchThreads(const ScopedTorchThreads&) = delete;
  ScopedTorchThreads& operator=(const ScopedTorchThreads&) = delete;

 private:
  int before_;
};

// A native policy that lets Ctrl-C through once per query.
class Interruptible final : public eval::Policy {
 public:
  explicit Interruptible(eval::Policy* p) : p_(p) {}
  std::string name() const override { return p_->name(); }
  void Reset(int n) override { p_->Reset(n); }
  void BeginEpisode(int env) override { p_->BeginEpisode(env); }
  std::vector<core::Action> Act(const std::vector<eval::PolicyInput>& inputs) override {
    {
      py::gil_scoped_acquire gil;
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    }
    return p_->Act(inputs);
  }

 private:
  eval::Policy* p_;
};

py::object Evaluate(const py::object& policy, const std::vector<std::string>& tasks, int episodes,
                    int num_envs, int env_threads, const std::string& out,
                    const std::map<std::string, double>& params, bool validation,
                    const std::string& condition, bool progress, const std::string& trace,
                    bool allow_more_episodes) {
  if (episodes < 1) throw py::value_error(fmt::format("episodes={} must be >= 1", episodes));
  if (num_envs < 1) throw py::value_error(fmt::format("num_envs={} must be >= 1", num_envs));
  if (env_threads < 0) throw py::value_error(fmt::format("env_threads={} must be >= 0", env_threads));
  eval::BenchmarkConfig config;
  config.tasks = eval::ResolveTaskList(tasks);
  config.episodes = episodes;
  config.seed_base = validation ? eval::kValidationSeedBase : eval::kEvalSeedBase;
  config.params = params;
  config.num_envs = num_envs;
  config.env_threads = env_threads;
  config.out_path = out;
  config.trace_path = trace;
  config.progress = progress;
  config.condition = condition;
  config.allow_more_episodes = allow_more_episodes;

  std::unique_ptr<eval::Policy> owned;
  eval::Policy* run = nullptr;
  if (py::isinstance<PyPolicy>(policy)) {
    PyPolicy& p = policy.cast<PyPolicy&>();
    if (eval::VlaPolicy* v = p.vla()) eval::DescribeCheckpoint(*v, p.path(), &config);
    owned = std::make_unique<Interruptible>(p.get());
  } else {
    // python/muvla/__init__.py hands over (act(obs, is_first, envs), reset or None, name)
    const py::tuple t = policy.cast<py::tuple>();
    owned = std::make_unique<CallbackPolicy>(t[0], t[1], t[2].cast<std::string>());
  }
  run = owned.get();
  nlohmann::json doc;
  // a model's forward gets the cores the stepping workers leave free (as in `muvla eval`),
  // unless load_policy was given its threads; the caller's setting comes back after
  int forward_threads = torch::get_num_threads();
  if (py::isinstance<PyPolicy>(policy)) {
    PyPolicy& p = policy.cast<PyPolicy&>();
    p.ForgetSlots();
    if (p.vla() != nullptr && p.threads() == 0)
      forward_threads = eval::RolloutForwardThreads(0, env_threads, num_envs, config.pipeline);
  }
  {
    py::gil_scoped_release release;
    const ScopedTorchThreads scoped(forward_threads);
    doc = eval::RunBenchmark(config, run);
  }
  return ToPython(doc);
}

}  // namespace

}  // namespace muvla::python

PYBIND11_MODULE(_muvla, m) {
  using namespace muvla;
  using namespace muvla::python;
  core::ConfigureProcess();  // one BLAS thread beside libtorch's pool; malloc thresholds
  m.doc() = "muvla: recurrent-memory VLA policies and the MIKASA-Robo-VLA benchmark";
  py::register_exception<core::Error>(m, "Error", PyExc_RuntimeError);
  m.attr("EVAL_SEED_BASE") = eval::kEvalSeedBase;
  m.attr("VALIDATION_SEED_BASE") = eval::kValidationSeedBase;

  m.def("tasks", [] {
    std::vector<std::string> names;
    for (const sim::TaskEntry& e : sim::Registry()) names.push_back(e.name);
    return names;
  }, "The registered task ids, in registry order.");
  m.def("splits", [] {
    py::dict d;
    for (const eval::TableSplit& s : eval::TableSplits()) d[py::str(s.id)] = s.tasks;
    return d;
  }, "Table 1's splits: {'train': [...], 'matched': [...], 'novel': [...]}.");
  m.def("resolve_tasks", &eval::ResolveTaskList, py::arg("spec"),
        "Task ids of a list of splits and ids (['train'], ['RememberColor5-VLA-v0,TakeItBack-VLA-v0']).");

  py::class_<Env>(m, "Env", "One task instance (Gymnasium's Env conventions). Make it with muvla.make.")
      .def(py::init<const std::string&, const sim::TaskParams&>(), py::arg("task"),
           py::arg("params") = sim::TaskParams{})
      .def("reset", &Env::Reset, py::arg("seed") = py::none(),
           "reset(seed=None) -> (obs, info). A seed gives a bit-identical episode; None draws one.")
      .def("step", &Env::Step, py::arg("action"),
           "step(action) -> (obs, reward, terminated, truncated, info)")
      .def("render", &Env::Render, "The last observation's cameras side by side, H×(W·cameras)×3 uint8.")
      .def("expert_action", &Env::ExpertAction, "The privileged scripted expert's action now.")
      .def("object_places", &Env::ObjectPlaces,
           "object_places() -> (places (N, 3), visible (N,)): the privileged place of each tracked "
           "object now (world frame, m) and whether the cameras can see it (docs/TASKS.md).")
      .def("close", [](Env&) {})
      .def_property_readonly("observation_space", &Env::ObservationSpace)
      .def_property_readonly("action_space", [](const Env&) {
        return Space({core::kActionDim}, "float32", -1, 1);
      })
      .def_property_readonly("spec", [](const Env& e) {
        const sim::TaskSpec& s = e.spec();
        py::dict d;
        d["name"] = s.name;
        d["family"] = s.family;
        d["horizon"] = s.horizon;
        d["instruction"] = s.instruction;
        d["cameras"] = s.cameras;
        d["image_size"] = s.image_size;
        d["success_terminates"] = s.success_terminates;
        d["params"] = ToDict(s.params);
        return d;
      })
      .def_property_readonly("elapsed_steps", [](Env& e) { return e.task().elapsed_steps(); })
      .def_property_readonly("success_once", [](Env& e) { return e.task().success_once(); })
      .def_property_readonly("phase", [](Env& e) { return e.task().phase(); })
      .def_property_readonly("done", [](Env& e) { return e.started() && e.task().done(); });

  py::class_<PyPolicy>(m, "Policy", "A muvla policy: recurrent, batched over environment slots.")
      .def("reset", &PyPolicy::Reset, py::arg("n_envs") = 1,
           "reset(n_envs): n_envs slots, each with its own recurrent state.")
      .def("act", &PyPolicy::Act, py::arg("obs_batch"), py::arg("is_first") = py::none(),
           py::arg("envs") = py::none(),
           "act(obs_batch, is_first=None, envs=None) -> (n, 7) float32 actions. One query: slot "
           "envs[i] (default i) sees obs_batch[i]; is_first[i] starts its episode first. The memory "
           "advances once per query (receding horizon; chunk > 1: once per chunk).")
      .def("state", &PyPolicy::State, "The recurrent state of every slot (memory, queued actions, first frames).")
      .def("set_state", &PyPolicy::SetState, py::arg("state"), "Restores a state() dict.")
      .def_property_readonly("n_envs", &PyPolicy::num_envs)
      .def_property_readonly("info", &PyPolicy::Info)
      .def_property_readonly("name", [](PyPolicy& p) { return p.get()->name(); });

  m.def("load_policy",
        [](const std::string& run, int chunk, bool hard_goal, int threads,
           const std::string& compute) {
          if (chunk < 1) throw py::value_error(fmt::format("chunk={} must be >= 1", chunk));
          if (threads < 0) throw py::value_error(fmt::format("threads={} must be >= 0", threads));
          if (!compute.empty() && compute != "float32" && compute != "bfloat16")
            throw py::value_error(
                fmt::format("compute='{}' must be 'float32' or 'bfloat16'", compute));
          if (threads > 0) torch::set_num_threads(threads);
          std::unique_ptr<eval::Policy> p;
          {
            py::gil_scoped_release release;
            eval::VlaPolicyOptions options;
            options.chunk_exec = chunk;
            options.hard_goal = hard_goal;
            options.compute = compute;
            p = eval::LoadVlaPolicy(run, options);
          }
          return PyPolicy(std::move(p), "vla", run, threads);
        },
        py::arg("run"), py::arg("chunk") = 1, py::arg("hard_goal") = false, py::arg("threads") = 0,
        py::arg("compute") = "",
        "A trained checkpoint (a run directory with 'latest', a step folder, or a released run).");
  m.def("reference_policy",
        [](const std::string& name, uint64_t seed) {
          return PyPolicy(eval::MakeReferencePolicy(name, seed), name, "");
        },
        py::arg("name"), py::arg("seed") = 0, "expert | random | zero.");
  m.def("_evaluate", &Evaluate, py::arg("policy"), py::arg("tasks"), py::arg("episodes"),
        py::arg("num_envs"), py::arg("env_threads"), py::arg("out"), py::arg("params"),
        py::arg("validation"), py::arg("condition"), py::arg("progress"), py::arg("trace"),
        py::arg("allow_more_episodes"));
  m.def("_parse_task_params", &sim::ParseTaskParams);
}
