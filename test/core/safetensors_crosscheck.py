#!/usr/bin/env python3
"""Independent safetensors reader/writer in plain numpy, used by core_safetensors_test.

Usage: safetensors_crosscheck.py DIR
  reads DIR/from_cpp.safetensors (written by the C++ test) and checks every value,
  writes DIR/from_numpy.safetensors for the C++ side to check.
Exits non-zero with a message on any mismatch.
"""
import json
import struct
import sys

import numpy as np

DTYPES = {"BOOL": np.bool_, "U8": np.uint8, "I8": np.int8, "I16": np.int16, "U16": np.uint16,
          "F16": np.float16, "I32": np.int32, "U32": np.uint32, "F32": np.float32,
          "F64": np.float64, "I64": np.int64, "U64": np.uint64}


def load(path):
    data = open(path, "rb").read()
    (n,) = struct.unpack("<Q", data[:8])
    assert n % 8 == 0, f"header size {n} not a multiple of 8"
    header = json.loads(data[8:8 + n].decode("utf-8"))
    meta = header.pop("__metadata__", {})
    buf = data[8 + n:]
    out = {}
    for name, info in header.items():
        b, e = info["data_offsets"]
        arr = np.frombuffer(buf[b:e], dtype=np.dtype(DTYPES[info["dtype"]]).newbyteorder("<"))
        out[name] = arr.reshape(info["shape"])
    end = max([v["data_offsets"][1] for v in header.values()] + [0])
    assert end == len(buf), f"buffer has {len(buf)} bytes, tensors end at {end}"
    return out, meta


def save(path, tensors, meta):
    header, blobs, off = {}, [], 0
    for name, arr in tensors:  # deliberately not sorted by name
        raw = np.ascontiguousarray(arr).astype(arr.dtype.newbyteorder("<")).tobytes()
        code = [k for k, v in DTYPES.items() if np.dtype(v) == arr.dtype][0]
        header[name] = {"dtype": code, "shape": list(arr.shape),
                        "data_offsets": [off, off + len(raw)]}
        blobs.append(raw)
        off += len(raw)
    header["__metadata__"] = meta
    text = json.dumps(header).encode("utf-8")
    text += b" " * ((8 - len(text) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)) + text + b"".join(blobs))


def main():
    d = sys.argv[1]
    t, meta = load(d + "/from_cpp.safetensors")
    assert meta == {"format": "muvla-test"}, meta
    assert set(t) == {"a", "b", "c.img", "h"}, sorted(t)
    np.testing.assert_array_equal(t["a"], (0.5 * np.arange(12, dtype=np.float32) - 2).reshape(3, 4))
    np.testing.assert_array_equal(t["b"], np.arange(6, dtype=np.int64) * 1000000007 - 3)
    expect_img = (np.arange(24) * 11).astype(np.uint8).reshape(2, 3, 4)
    np.testing.assert_array_equal(t["c.img"], expect_img)
    np.testing.assert_array_equal(t["h"], np.array([1, -2, 65504], dtype=np.float16))
    save(d + "/from_numpy.safetensors",
         [("z", (0.25 * np.arange(4) + 1.0).reshape(2, 2)),
          ("y", (-300 * np.arange(6)).astype(np.int16)),
          ("flag", np.array([True, False, True]))],
         {"writer": "numpy"})
    print("safetensors cross-check: ok")


if __name__ == "__main__":
    main()
