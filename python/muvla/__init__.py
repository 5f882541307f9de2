"""muvla from Python: the MIKASA-Robo-VLA tasks, muvla's recurrent policies, the benchmark protocol.

    import muvla
    env = muvla.make("RememberColor5-VLA-v0")
    obs, info = env.reset(seed=muvla.EVAL_SEED_BASE)
    policy = muvla.load_policy("models/recall/rc5-k2-ft")
    policy.reset(1)
    action = policy.act([obs], is_first=[True])[0]
    obs, reward, terminated, truncated, info = env.step(action)

    results = muvla.evaluate(policy, "RememberColor5-VLA-v0", episodes=100)   # muvla eval's document
    results = muvla.evaluate(my_policy, "train", episodes=10)                 # any Python policy

docs/PYTHON.md describes every call.
"""
import inspect
import os

# OpenMP threads sleep instead of spinning when they wait (core::ReexecWithPassiveThreadWaits;
# docs/PERFORMANCE.md, "Under load"). libgomp reads this once, when it loads: it applies when
# muvla is imported before anything that loads libgomp (torch, for one); an explicit value wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from ._muvla import (EVAL_SEED_BASE, VALIDATION_SEED_BASE, Env, Error, Policy, load_policy,
                     reference_policy, resolve_tasks, splits, tasks)
from ._muvla import _evaluate as _muvla_evaluate

__all__ = ["EVAL_SEED_BASE", "VALIDATION_SEED_BASE", "Env", "Error", "Policy", "evaluate",
           "load_policy", "make", "reference_policy", "resolve_tasks", "splits", "tasks"]


def make(task_id, **params):
    """An environment of task `task_id` with task parameters overridden by name
    (make("RememberColor5-VLA-v0", empty_steps=20)); unknown names raise muvla.Error."""
    return Env(task_id, {str(k): float(v) for k, v in params.items()})


def _takes_envs(fn):
    """Whether fn(obs_batch, is_first, envs) can be called with three arguments."""
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return False
    positional = 0
    for p in sig.parameters.values():
        if p.kind == p.VAR_POSITIONAL:
            return True
        if p.name == "envs":
            return True
        if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD):
            positional += 1
    return positional >= 3


def _adapt(policy):
    """(act(obs_batch, is_first, envs), reset or None, name) for a Python policy: an object
    with act(obs_batch, is_first[, envs]) and optionally reset(n_envs), or a plain callable."""
    act = getattr(policy, "act", None)
    if act is None:
        if not callable(policy):
            raise TypeError("evaluate: the policy must be a muvla.Policy, an object with "
                            "act(obs_batch, is_first[, envs]), or a callable; got "
                            f"{type(policy).__name__}")
        act = policy
    reset = getattr(policy, "reset", None) if act is not policy else None
    if reset is not None and not callable(reset):
        reset = None
    name = getattr(policy, "name", None)
    if not isinstance(name, str):
        name = getattr(policy, "__name__", None) or type(policy).__name__
    call = act if _takes_envs(act) else (lambda obs, first, envs: act(obs, first))
    return (call, reset, "python:" + name)


def evaluate(policy, tasks="train", episodes=50, *, num_envs=1, env_threads=0, out=None,
             params=None, validation=False, condition=None, progress=True, trace=None,
             allow_more_episodes=False):
    """Runs the benchmark protocol (episode i seeded EVAL_SEED_BASE + i, success_once) and
    returns the results document of `muvla eval` (docs/FORMATS.md), as a dict.

    policy: a muvla.Policy (load_policy, reference_policy), or a Python policy: an object with
        act(obs_batch, is_first[, envs]) -> (n, 7) actions and optionally reset(n_envs), or such
        a callable. is_first[i] marks the first observation of an episode; envs[i] is its slot.
    tasks: a split (train, matched, novel, all), a task id, or a list or comma list of them.
    out: a results file, written after every episode; a second call resumes it.
    validation: seeds VALIDATION_SEED_BASE + i (recipe decisions), not the protocol's.
    """
    task_list = [tasks] if isinstance(tasks, str) else list(tasks)
    if not isinstance(policy, Policy):
        policy = _adapt(policy)
    return _muvla_evaluate(policy, task_list, int(episodes), int(num_envs), int(env_threads),
                           "" if out is None else str(out),
                           {str(k): float(v) for k, v in (params or {}).items()},
                           bool(validation), "" if condition is None else str(condition),
                           bool(progress), "" if trace is None else str(trace),
                           bool(allow_more_episodes))

