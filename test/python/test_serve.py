"""`muvla serve` on loopback against in-process evaluation: a benchmark run through the server
gives muvla.evaluate's episodes; several clients at once each get the actions of their own
in-process reference; bad requests get error replies while the others are served; a vanished
client's session times out."""
import os
import signal
import subprocess
import threading
import time

import msgpack
import numpy as np
import pytest
import zmq

import muvla
from muvla.client import PolicyClient, RemotePolicy, ServerError

SOURCE = os.environ.get("MUVLA_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
MUVLA = os.environ.get("MUVLA_BIN", "muvla")
RUN = os.path.join(SOURCE, "models", "recall", "rc5-k2-ft")
TASK = "RememberColor5-VLA-v0"


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    address = "ipc://" + str(tmp_path_factory.mktemp("serve") / "policy.sock")
    proc = subprocess.Popen([MUVLA, "serve", "--checkpoint", RUN, "--bind", address,
                             "--max-sessions", "12", "--session-timeout", "2", "--threads", "1"],
                            stderr=subprocess.PIPE, text=True)
    with PolicyClient(address, timeout_s=60) as c:
        hello = c.hello()  # waits for the server to bind (ZeroMQ queues the request)
    assert hello["server"] == "muvla" and hello["protocol"] == 1
    yield address
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "muvla serve:" in err


# The server answers sessions that query together in one batched forward; a batch of another
# size rounds the floats differently (at most ~2e-6 in an action, measured), never more: a mixed-up
# state would differ by orders of magnitude more.
ACTION_TOLERANCE = 1e-5


def episodes_of(doc):
    return [(e["i"], e["success_once"], e["length"]) for e in doc["tasks"][TASK]["episodes"]]


def returns_of(doc):
    return np.array([e["return"] for e in doc["tasks"][TASK]["episodes"]])


def test_a_benchmark_through_the_server_equals_in_process_evaluation(server):
    local = muvla.evaluate(muvla.load_policy(RUN), TASK, episodes=3, num_envs=2, progress=False)
    remote = RemotePolicy(server)
    doc = muvla.evaluate(remote, TASK, episodes=3, num_envs=2, progress=False)
    remote.close()
    assert doc["policy"].startswith("python:remote:vla:")
    assert episodes_of(doc) == episodes_of(local)
    np.testing.assert_allclose(returns_of(doc), returns_of(local), atol=1e-4)


def run_client(address, seed, out):
    """One client running one episode on the server, recording what it saw and got."""
    env = muvla.make(TASK)
    obs, _ = env.reset(seed=seed)
    seen, actions = [], []
    with PolicyClient(address) as c:
        s = c.new_session()
        first = True
        while True:
            a = c.act(s, obs, is_first=first)
            first = False
            seen.append(obs)
            actions.append(a)
            obs, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                break
        c.close_session(s)
    out[seed] = (seen, actions)


def test_many_clients_at_once_each_get_their_own_in_process_actions(server):
    out = {}
    threads = [threading.Thread(target=run_client, args=(server, 500 + k, out)) for k in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    assert sorted(out) == [500 + k for k in range(6)]
    worst = 0.0
    for seed, (seen, actions) in out.items():
        ref = muvla.load_policy(RUN)  # this client's own reference, one query at a time
        ref.reset(1)
        for t, (obs, got) in enumerate(zip(seen, actions)):
            want = ref.act([obs], [t == 0])[0]
            worst = max(worst, float(np.max(np.abs(want - got))))
    assert worst <= ACTION_TOLERANCE, f"worst |server - in-process| action difference {worst}"


def test_bad_requests_get_error_replies_and_the_server_goes_on(server):
    ctx = zmq.Context.instance()
    raw = ctx.socket(zmq.DEALER)
    raw.setsockopt(zmq.LINGER, 0)
    raw.connect(server)

    def ask(payload):
        raw.send(payload)
        assert raw.poll(30000), "no reply"
        return msgpack.unpackb(raw.recv(), raw=False)

    r = ask(b"\xc1 not msgpack")
    assert not r["ok"] and r["code"] == "bad_request"
    r = ask(msgpack.packb({"v": 1, "op": "act", "id": 9, "session": "nope", "is_first": True,
                           "obs": {"images": {}, "proprio": [0] * 7, "instruction": ""}}))
    assert r["code"] == "bad_request" and r["id"] == 9 and "0 cameras" in r["error"]
    r = ask(msgpack.packb({"v": 1, "op": "close", "session": "nope"}))
    assert r["code"] == "unknown_session"
    r = ask(b"\x00" * (9 << 20))
    assert r["code"] == "too_large"
    env = muvla.make(TASK)
    obs, _ = env.reset(seed=1)
    with PolicyClient(server) as c:
        s = c.new_session()
        bad = dict(obs, images={"base": obs["images"]["base"]})
        with pytest.raises(ServerError, match="bad_observation: the model takes 2 cameras"):
            c.act(s, bad, True)
        assert c.act(s, obs, True).shape == (7,)  # still served
        c.close_session(s)
    raw.close(0)


def test_a_vanished_clients_session_times_out(server):
    env = muvla.make(TASK)
    obs, _ = env.reset(seed=2)
    c = PolicyClient(server)
    s = c.new_session()
    c.act(s, obs, True)
    time.sleep(3.5)  # the server's --session-timeout is 2 s
    with pytest.raises(ServerError, match="unknown_session"):
        c.act(s, obs, False)
    c.close()
