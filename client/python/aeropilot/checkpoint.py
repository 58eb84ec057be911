"""Reader and writer of the checkpoint container (docs/checkpoint-format.md).

Layout: magic b"APCKPT01", a little-endian uint64 header length, a UTF-8 JSON
header {"format", "version", "metadata", "tensors": [{name, dtype, shape,
offset}]}, then the tensors' raw little-endian bytes (row-major).
"""
import json
import struct

import numpy as np

MAGIC = b"APCKPT01"
FORMAT = "aeropilot-checkpoint"
VERSION = 1
_DTYPES = {"f32": np.dtype("<f4"), "f64": np.dtype("<f8")}


class CheckpointError(ValueError):
    """A malformed or unsupported checkpoint; the message says what is wrong."""


def parse(data, where="checkpoint"):
    """(metadata dict, {name: numpy array}) from a checkpoint's bytes."""
    data = memoryview(bytes(data))
    if len(data) < 16 or bytes(data[:8]) != MAGIC:
        raise CheckpointError(f"{where}: not an aeropilot checkpoint (bad magic)")
    (length,) = struct.unpack("<Q", data[8:16])
    if length > len(data) - 16:
        raise CheckpointError(f"{where}: truncated header")
    try:
        header = json.loads(bytes(data[16:16 + length]).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise CheckpointError(f"{where}: header is not JSON: {error}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT \
            or header.get("version") != VERSION:
        raise CheckpointError(f"{where}: unsupported format or version")
    body = data[16 + length:]
    tensors = {}
    try:
        for entry in header.get("tensors", []):
            name, dtype_name = entry["name"], entry["dtype"]
            if dtype_name not in _DTYPES:
                raise CheckpointError(f"{where}: tensor '{name}' has dtype {dtype_name}")
            shape = tuple(int(d) for d in entry["shape"])
            if any(d < 0 for d in shape):
                raise CheckpointError(f"{where}: tensor '{name}' has a negative dim")
            dtype = _DTYPES[dtype_name]
            count = int(np.prod(shape, dtype=np.int64))
            offset = int(entry["offset"])
            if offset < 0 or offset + count * dtype.itemsize > len(body):
                raise CheckpointError(f"{where}: tensor '{name}' runs past the end")
            tensors[name] = np.frombuffer(body, dtype, count, offset).reshape(shape)
    except (KeyError, TypeError, ValueError) as error:
        if isinstance(error, CheckpointError):
            raise
        raise CheckpointError(f"{where}: bad tensor table: {error!r}") from None
    return header.get("metadata", {}), tensors


def load(path):
    """parse() of a file."""
    with open(path, "rb") as f:
        return parse(f.read(), where=str(path))


def serialize(metadata, tensors):
    """Checkpoint bytes from metadata and {name: array} (float32 arrays as f32, else f64)."""
    entries, chunks, offset = [], [], 0
    for name, array in tensors.items():
        array = np.asarray(array)
        dtype_name = "f32" if array.dtype == np.float32 else "f64"
        raw = np.ascontiguousarray(array, dtype=_DTYPES[dtype_name]).tobytes()
        entries.append({"name": name, "dtype": dtype_name, "shape": list(array.shape),
                        "offset": offset})
        chunks.append(raw)
        offset += len(raw)
    header = json.dumps({"format": FORMAT, "version": VERSION, "metadata": metadata,
                         "tensors": entries}).encode("utf-8")
    return MAGIC + struct.pack("<Q", len(header)) + header + b"".join(chunks)
