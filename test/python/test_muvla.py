"""The Python module against muvla's own C++ paths: the same episodes as `muvla eval`, the same
expert episodes from a Python loop as from the benchmark, the recurrent state saved and restored,
and bad input refused with its name. Run by ctest (python_test) with PYTHONPATH=build/python,
MUVLA_BIN (the muvla binary) and MUVLA_SOURCE_DIR set."""
import json
import os
import subprocess

import numpy as np
import pytest

import muvla

SOURCE = os.environ.get("MUVLA_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
MUVLA = os.environ.get("MUVLA_BIN", "muvla")
RUN = os.path.join(SOURCE, "models", "recall", "rc5-k2-ft")  # a released run (K = 2)
TASK = "RememberColor5-VLA-v0"


def episodes_of(doc, task):
    return [(e["i"], e["seed"], e["success_once"], e["length"], e["first_success"],
             round(e["return"], 9)) for e in doc["tasks"][task]["episodes"]]


def test_tasks_splits_and_resolution():
    names = muvla.tasks()
    assert TASK in names and len(names) == len(set(names))
    splits = muvla.splits()
    assert set(splits) == {"train", "matched", "novel"}
    assert sum(len(v) for v in splits.values()) == 23
    assert muvla.resolve_tasks(["train"]) == splits["train"]
    goal = muvla.resolve_tasks(["libero-goal"])  # a LIBERO-style suite
    assert goal[0] == "LiberoGoal0-v0" and len(goal) == 10 and set(goal) <= set(names)
    with pytest.raises(muvla.Error, match="unknown task 'Nope'"):
        muvla.resolve_tasks(["Nope"])


def test_env_follows_gymnasium_conventions_and_is_deterministic():
    env = muvla.make(TASK)
    assert env.action_space == {"shape": (7,), "dtype": "float32", "low": -1.0, "high": 1.0}
    assert set(env.observation_space["images"]) == {"base", "wrist"}
    a, info = env.reset(seed=7)
    b, _ = muvla.make(TASK).reset(seed=7)
    assert info["seed"] == 7 and "target" in info
    assert a["images"]["base"].shape == (128, 128, 3) and a["images"]["base"].dtype == np.uint8
    assert a["proprio"].shape == (7,) and a["proprio"].dtype == np.float32
    assert a["step"] == 0 and a["phase"] == "cue" and "color" in a["instruction"]
    for cam in ("base", "wrist"):
        np.testing.assert_array_equal(a["images"][cam], b["images"][cam])
    obs, reward, terminated, truncated, info = env.step(np.zeros(7, np.float32))
    assert obs["step"] == 1 and isinstance(reward, float)
    assert not terminated and not truncated and info["elapsed_steps"] == 1
    assert env.render().shape == (128, 256, 3)
    c, _ = env.reset(seed=8)
    assert not np.array_equal(c["images"]["base"], a["images"]["base"])


def test_env_refuses_bad_actions_and_calls_out_of_order():
    env = muvla.make(TASK)
    with pytest.raises(ValueError, match="before reset"):
        env.step(np.zeros(7))
    env.reset(seed=1)
    with pytest.raises(ValueError, match=r"action\[2\] = 1.5 is not in \[-1, 1\]"):
        env.step([0, 0, 1.5, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="7 numbers"):
        env.step([0, 0, 0])
    with pytest.raises(ValueError, match=r"action\[0\] = nan"):
        env.step([float("nan")] + [0] * 6)
    with pytest.raises(muvla.Error, match="unknown task parameter 'bogus'"):
        muvla.make(TASK, bogus=1)
    params = muvla.make(TASK, empty_steps=4).spec["params"]
    assert params["empty_steps"] == 4


def test_a_python_expert_loop_matches_the_benchmarks_expert_episodes():
    """Env.reset/step/expert_action driven from Python: the same episodes as eval::RunBenchmark."""
    doc = muvla.evaluate(muvla.reference_policy("expert"), TASK, episodes=2, progress=False)
    mine = []
    env = muvla.make(TASK)
    for i in range(2):
        seed = muvla.EVAL_SEED_BASE + i
        env.reset(seed=seed)
        ret, first, length = 0.0, -1, 0
        while True:
            obs, reward, terminated, truncated, info = env.step(env.expert_action())
            length += 1
            ret += reward
            if info["success"] and first < 0:
                first = length
            if terminated or truncated:
                break
        mine.append((i, seed, info["success_once"], length, first, round(ret, 9)))
    assert mine == episodes_of(doc, TASK)


def test_object_places_are_the_cue_then_every_candidate():
    """Env.object_places(): RememberColor's candidates by identity, the target alone visible
    during the cue, none in the empty phase, all from the reveal on."""
    env = muvla.make("RememberColor3-VLA-v0", render=0)
    with pytest.raises(ValueError):
        env.object_places()
    obs, info = env.reset(seed=5)
    target = int(info["target"])
    phases = set()
    while True:
        places, visible = env.object_places()
        assert places.shape == (3, 3) and visible.shape == (3,) and visible.dtype == bool
        phases.add(obs["phase"])
        if obs["phase"] == "empty":
            assert not visible.any()
        elif obs["phase"] == "cue":
            assert visible.sum() == 1 and visible[target]
        else:
            assert visible.all()
            assert (abs(places[:, 2] - 0.02) < 0.01).all(), places
        obs, reward, terminated, truncated, info = env.step(env.expert_action())
        if terminated or truncated:
            break
    assert phases == {"cue", "empty", "act"}


def test_evaluate_gives_muvla_evals_episodes_natively_and_through_a_python_policy(tmp_path):
    out = tmp_path / "cli.json"
    subprocess.run([MUVLA, "eval", "--checkpoint", RUN, "--task", TASK, "--episodes", "3",
                    "--num-envs", "2", "--out", str(out)], check=True, capture_output=True)
    cli = json.loads(out.read_text())
    loaded = muvla.load_policy(RUN)
    loaded.reset(1)
    native = muvla.evaluate(loaded, TASK, episodes=3, num_envs=2, progress=False)
    assert loaded.n_envs == 0  # evaluate used its own slots: reset again before acting by hand
    assert episodes_of(native, TASK) == episodes_of(cli, TASK)
    assert native["checkpoint"]["weights_sha256"] == cli["checkpoint"]["weights_sha256"]
    assert native["condition"] == cli["condition"] and native["policy"] == cli["policy"]

    class Wrapped:  # every observation goes through Python dicts and back
        name = "wrapped-k2"

        def __init__(self):
            self.inner = muvla.load_policy(RUN)
            self.resets = []

        def reset(self, n_envs):
            self.resets.append(n_envs)
            self.inner.reset(n_envs)

        def act(self, obs_batch, is_first, envs):
            return self.inner.act(obs_batch, is_first, envs)

    wrapped = Wrapped()
    doc = muvla.evaluate(wrapped, TASK, episodes=3, num_envs=2, progress=False)
    assert wrapped.resets == [2]
    assert doc["policy"] == "python:wrapped-k2" and doc["checkpoint"] is None
    assert episodes_of(doc, TASK) == episodes_of(cli, TASK)


def test_evaluate_writes_and_resumes_its_results_file(tmp_path):
    out = tmp_path / "zero.json"
    calls = []

    def zero(obs_batch, is_first):  # a two-argument callable
        calls.append(len(obs_batch))
        return np.zeros((len(obs_batch), 7), np.float32)

    first = muvla.evaluate(zero, TASK, episodes=2, out=out, progress=False)
    n = len(calls)
    again = muvla.evaluate(zero, TASK, episodes=2, out=out, progress=False)
    assert len(calls) == n  # nothing left to run
    assert episodes_of(again, TASK) == episodes_of(first, TASK)
    assert json.loads(out.read_text())["tasks"][TASK]["episodes_done"] == 2


def test_the_recurrent_state_saves_and_restores_exactly():
    env = muvla.make(TASK)
    obs, _ = env.reset(seed=muvla.EVAL_SEED_BASE)
    policy = muvla.load_policy(RUN)
    policy.reset(1)
    first = True
    for _ in range(6):  # through the cue phase into the empty one
        obs, *_ = env.step(policy.act([obs], [first])[0])
        first = False
    saved = policy.state()
    assert saved["memory"].shape == (1, policy.info["memory_tokens"], saved["memory"].shape[2])
    a = policy.act([obs], [False])
    policy.act([obs], [False])  # the memory moves on
    policy.set_state(saved)
    np.testing.assert_array_equal(policy.act([obs], [False]), a)
    # a fresh memory (is_first) answers differently in the empty phase: the state matters
    policy.set_state(saved)
    assert not np.array_equal(policy.act([obs], [True]), a)

    bad = dict(saved, memory=np.zeros((2, 3), np.float32))
    with pytest.raises(muvla.Error, match="memory of shape"):
        policy.set_state(bad)
    with pytest.raises(muvla.Error, match="NaN or Inf"):
        policy.set_state(dict(saved, memory=np.full_like(saved["memory"], np.nan)))


def test_bad_observations_and_policies_are_named():
    policy = muvla.load_policy(RUN)
    env = muvla.make(TASK)
    obs, _ = env.reset(seed=3)
    bad = dict(obs, images=dict(obs["images"], base=obs["images"]["base"].astype(np.float32)))
    with pytest.raises(ValueError, match=r"obs_batch\[0\]\['images'\]\['base'\] must be an H×W×3 uint8"):
        policy.act([bad])
    with pytest.raises(ValueError, match=r"obs_batch\[1\]: the observation has no 'proprio'"):
        policy.act([obs, {"images": obs["images"], "instruction": ""}])
    policy.reset(2)
    with pytest.raises(ValueError, match="env 5 is not a slot"):
        policy.act([obs], envs=[5])
    with pytest.raises(ValueError, match="expert reads the simulator"):
        muvla.reference_policy("expert").act([obs])

    with pytest.raises(ValueError, match=r"policy 'python:short' returned \(1, 6\)"):
        def short(obs_batch, is_first):
            return np.zeros((len(obs_batch), 6))
        muvla.evaluate(short, TASK, episodes=1, progress=False)

    class Boom(Exception):
        pass

    def boom(obs_batch, is_first):
        raise Boom("from the policy")

    with pytest.raises(Boom, match="from the policy"):
        muvla.evaluate(boom, TASK, episodes=1, progress=False)
    with pytest.raises(TypeError, match="must be a muvla.Policy"):
        muvla.evaluate(42, TASK, episodes=1)
