"""A client of `muvla serve` (ZeroMQ + msgpack, docs/FORMATS.md "Policy server"), with Debian's
python3-zmq and python3-msgpack; it needs neither the muvla module nor NumPy beyond the arrays
it sends.

    from muvla.client import PolicyClient, RemotePolicy
    client = PolicyClient("tcp://127.0.0.1:5555")
    session = client.new_session()
    action = client.act(session, obs, is_first=True)        # obs as muvla.Env returns it
    client.close_session(session)

    muvla.evaluate(RemotePolicy("tcp://127.0.0.1:5555"), "RememberColor5-VLA-v0", episodes=10)
"""
import itertools

import msgpack
import numpy as np
import zmq

PROTOCOL = 1


class ServerError(RuntimeError):
    """An error reply: `code` is the server's reason (bad_request, too_large, unknown_session,
    full, bad_observation, internal)."""

    def __init__(self, code, message):
        super().__init__(f"{code}: {message}")
        self.code = code


def encode_observation(obs):
    """An observation dict (images, proprio, instruction[, step, phase]) as the schema's map."""
    images = {}
    for name, image in obs["images"].items():
        a = np.ascontiguousarray(image)
        if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] != 3:
            raise ValueError(f"images['{name}'] must be an H×W×3 uint8 array, got {a.dtype} {a.shape}")
        images[str(name)] = {"shape": list(a.shape), "dtype": "uint8", "data": a.data}
    out = {"images": images,
           "proprio": [float(v) for v in np.asarray(obs["proprio"], np.float32).reshape(-1)],
           "instruction": str(obs["instruction"])}
    if "step" in obs:
        out["step"] = int(obs["step"])
    if "phase" in obs:
        out["phase"] = str(obs["phase"])
    return out


class PolicyClient:
    """One connection (a DEALER socket) to a policy server. Requests may be pipelined: act_many
    sends every query before it waits, so that the server batches them into one forward."""

    def __init__(self, address="tcp://127.0.0.1:5555", timeout_s=60.0, context=None):
        self._context = context or zmq.Context.instance()
        self._socket = self._context.socket(zmq.DEALER)
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.connect(address)
        self._timeout_ms = int(timeout_s * 1000)
        self._ids = itertools.count(1)
        self.address = address

    def _send(self, request):
        rid = next(self._ids)
        request = dict(request, v=PROTOCOL, id=rid)
        self._socket.send(msgpack.packb(request, use_bin_type=True))
        return rid

    def _receive(self, ids):
        """The replies to `ids`, by id; raises ServerError for the first error among them."""
        replies = {}
        while len(replies) < len(ids):
            if not self._socket.poll(self._timeout_ms):
                raise TimeoutError(f"no reply from {self.address} within {self._timeout_ms / 1000:g} s")
            reply = msgpack.unpackb(self._socket.recv(), raw=False)
            if reply.get("id") in ids:
                replies[reply["id"]] = reply
        for rid in ids:
            if not replies[rid]["ok"]:
                raise ServerError(replies[rid]["code"], replies[rid]["error"])
        return replies

    def request(self, request):
        """One raw request (a dict without "v" and "id"), its reply dict."""
        rid = self._send(request)
        return self._receive([rid])[rid]

    def hello(self):
        return self.request({"op": "hello"})

    def new_session(self):
        """A new recurrent state on the server, owned by this client; its id."""
        return self.request({"op": "reset"})["session"]

    def act(self, session, obs, is_first=False):
        """The next action of `session` for `obs` (7 float32)."""
        return self.act_many([(session, obs, is_first)])[0]

    def act_many(self, queries):
        """[(session, obs, is_first), ...] -> the actions, in order; sent together."""
        ids = [self._send({"op": "act", "session": s, "obs": encode_observation(o),
                           "is_first": bool(f)}) for s, o, f in queries]
        replies = self._receive(ids)
        return [np.asarray(replies[i]["action"], np.float32) for i in ids]

    def close_session(self, session):
        self.request({"op": "close", "session": session})

    def close(self):
        self._socket.close(0)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class RemotePolicy:
    """A policy server as a muvla.evaluate policy: one server session per environment slot."""

    def __init__(self, address="tcp://127.0.0.1:5555", timeout_s=60.0):
        self.client = PolicyClient(address, timeout_s)
        self.name = "remote:" + self.client.hello()["policy"]
        self.sessions = []

    def reset(self, n_envs):
        for s in self.sessions:
            self.client.close_session(s)
        self.sessions = [self.client.new_session() for _ in range(n_envs)]

    def act(self, obs_batch, is_first, envs):
        actions = self.client.act_many(
            [(self.sessions[e], o, f) for o, f, e in zip(obs_batch, is_first, envs)])
        return np.stack(actions)

    def close(self):
        for s in self.sessions:
            self.client.close_session(s)
        self.sessions = []
        self.client.close()
