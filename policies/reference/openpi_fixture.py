#!/usr/bin/env python3
"""Writes msgpack messages as openpi's Python side packs them (msgpack with NumPy arrays as
maps of binary keys `__ndarray__`, `data`, `dtype`, `shape`, and NumPy scalars as
`__npgeneric__`), for tests/policies_openpi.rs to read. Run by hand:

    /tmp/ref/bin/pip install msgpack numpy
    /tmp/ref/bin/python policies/reference/openpi_fixture.py tests/fixtures/openpi
"""

import os
import sys

import msgpack
import numpy as np


def encode(obj):
    """The packing rule of openpi_client.msgpack_numpy, written out here."""
    if isinstance(obj, np.ndarray):
        return {b"__ndarray__": True, b"data": obj.tobytes(), b"dtype": obj.dtype.str,
                b"shape": obj.shape}
    if isinstance(obj, np.generic):
        return {b"__npgeneric__": True, b"data": obj.item(), b"dtype": obj.dtype.str}
    return obj


def main(out):
    os.makedirs(out, exist_ok=True)
    actions = (np.arange(2 * 7, dtype=np.float32).reshape(2, 7) - 7.0) / 1000.0
    actions[:, 6] = [1.0, 0.0]
    reply = {"actions": actions, "policy_timing": {"infer_ms": np.float32(12.5)},
             "reasoning": "TASK: put the carrot on the plate. MOVE: move left"}
    with open(os.path.join(out, "reply.msgpack"), "wb") as f:
        f.write(msgpack.packb(reply, default=encode))
    image = np.arange(2 * 2 * 3, dtype=np.uint8).reshape(2, 2, 3)
    obs = {"observation/image": image, "observation/state": np.zeros(7, dtype=np.float32),
           "prompt": "put the carrot on the plate"}
    with open(os.path.join(out, "observation.msgpack"), "wb") as f:
        f.write(msgpack.packb(obs, default=encode))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/fixtures/openpi")
