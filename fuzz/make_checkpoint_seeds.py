#!/usr/bin/env python3
"""Writes the crafted seeds of checkpoint_fuzzer into fuzz/corpus/checkpoint_fuzzer.

A small whole actor (3 -> 2 -> 4) and the shapes of issue 13's attacks: a layer bomb,
tensors aliasing one range, an overflowing shape, a deeply nested header. The shipped
checkpoints (tests/data/checkpoints, docs/data/policies) are further seeds that
tools/ci/fuzz.sh passes as they are.
"""
import json
import pathlib
import struct

OUT = pathlib.Path(__file__).resolve().parent / "corpus" / "checkpoint_fuzzer"


def container(header, data=b""):
    text = json.dumps(header, separators=(",", ":")).encode()
    return b"APCKPT01" + struct.pack("<Q", len(text)) + text + data


def policy(layers, tensors):
    return {"format": "aeropilot-checkpoint", "version": 1, "tensors": tensors, "metadata": {
        "format_version": 2, "policy": {
            "layers": layers, "action_mode": "gains", "decision_interval": 1,
            "normalisation": {"offset": [0, 0, 0], "scale": [1, 1, 1]},
            "action_map": [{"name": "k", "low": -1, "high": 1}] * 4}}}


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    tensors, data, offset = [], b"", 0
    for name, shape in (("actor/w0", [2, 3]), ("actor/b0", [2]), ("actor/w1", [4, 2]), ("actor/b1", [4])):
        n = 1
        for d in shape:
            n *= d
        tensors.append({"name": name, "dtype": "f32", "shape": shape, "offset": offset})
        data += struct.pack(f"<{n}f", *([0.25] * n))
        offset += 4 * n
    seeds = {
        "small_actor": container(policy([3, 2, 4], tensors), data),
        "layer_bomb": container(policy([3, 50000000, 4], [])),
        "aliases": container(policy([3, 4], [{"name": f"t{i}", "dtype": "f32", "shape": [16], "offset": 0}
                                             for i in range(4)]), bytes(64)),
        "overflow_shape": container(policy([3, 4], [{"name": "actor/w0", "dtype": "f64",
                                                     "shape": [2**62, 2**62, 4], "offset": 0}]), bytes(16)),
        "deep_header": b"APCKPT01" + struct.pack("<Q", 200) + b"[" * 100 + b"]" * 100,
    }
    for name, content in seeds.items():
        (OUT / name).write_bytes(content)


if __name__ == "__main__":
    main()
