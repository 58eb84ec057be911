"""Checkpoint bombs and checkpoint paths against the eval server (issue 13, classes 1 and 2).

One aeropilot-eval-server under the manifests' 2 GiB memory limit, started as the manifests
start it (`--checkpoint-dir` on a runs directory), takes each attack of the issue: a 570-byte
layer bomb, tensors aliasing one byte range, shapes whose element count overflows, a path to
/dev/zero, a FIFO, an /etc/shadow-style path outside the directory, a symbolic link out of
it. Each must be refused with the status and the limit or reason named, the server must stay
alive and serve another client, and its memory (cgroup peak over the whole module, else RSS)
stays under MEMORY_BOUND.
"""
import json
import os
import pathlib
import shutil
import struct
import tempfile
import time

import grpc
import pytest

import aeropilot  # noqa: F401  (puts the generated stubs on the path)
from aeropilot.v1 import env_pb2, eval_pb2, eval_pb2_grpc
from conftest import EVAL_SERVER, EVAL_SERVER_MEMORY, LimitedServer, REPO

# An idle eval server holds about 17 MiB; checkpoints are bounded at 16 MiB (and the
# tensors copied out of one at the same), so everything this module sends stays far below.
MEMORY_BOUND = 192 << 20
REAL_ACTOR = REPO / "tests" / "data" / "checkpoints" / "v1_gains_actor.apck"
UNREADABLE = ("is not a readable regular file in the checkpoint directory (missing, unreadable, "
              "not a regular file, or reached through a symbolic link)")


@pytest.fixture(scope="module")
def runs():
    root = pathlib.Path(tempfile.mkdtemp(prefix="aeropilot-hostile-ckpt-"))
    runs = root / "runs"
    (runs / "run1").mkdir(parents=True)
    shutil.copy(REAL_ACTOR, runs / "run1" / "best_actor.apck")
    (root / "outside.apck").write_bytes(REAL_ACTOR.read_bytes())
    os.symlink(root / "outside.apck", runs / "link_out.apck")
    os.symlink("/dev/zero", runs / "zero.apck")
    os.symlink(root, runs / "dir_out")
    os.mkfifo(runs / "fifo.apck")
    yield runs
    shutil.rmtree(root)


@pytest.fixture(scope="module")
def server(runs):
    s = LimitedServer(EVAL_SERVER, ["--checkpoint-dir", str(runs)], memory_bytes=EVAL_SERVER_MEMORY)
    yield s
    # A handler stuck in open() on the FIFO kept the old server from stopping at all.
    assert s.stop(timeout=15) == 0, s.log()


@pytest.fixture(scope="module")
def stub(server):
    channel = grpc.insecure_channel(server.target)
    yield eval_pb2_grpc.EvalServiceStub(channel)
    channel.close()


def evaluate(stub, policy, count=2, timeout=30):
    """(status code, details) of one Evaluate call; the result message is ignored."""
    try:
        for _ in stub.Evaluate(eval_pb2.EvaluateRequest(policy=policy, count=count), timeout=timeout):
            pass
        return grpc.StatusCode.OK, ""
    except grpc.RpcError as e:
        return e.code(), e.details()


def container(header, data=b""):
    text = json.dumps(header).encode()
    return b"APCKPT01" + struct.pack("<Q", len(text)) + text + data


def policy_header(layers, tensors=()):
    metadata = {
        "format_version": 2,
        "policy": {"layers": layers, "action_mode": "gains", "decision_interval": 1,
                   "normalisation": {"offset": [0, 0, 0], "scale": [1, 1, 1]},
                   "action_map": [{"name": "k", "low": -1, "high": 1}] * 4}}
    return {"format": "aeropilot-checkpoint", "version": 1, "metadata": metadata,
            "tensors": list(tensors)}


def memory_used(server):
    peak = server.cgroup.peak_bytes() if server.cgroup.usable else None
    return peak if peak is not None else server.rss_bytes()


def assert_still_serving(server, stub):
    assert server.alive(), server.describe() + "\n" + server.log()
    code, details = evaluate(stub, eval_pb2.Policy(baseline=eval_pb2.BaselinePolicy()), count=2)
    assert code == grpc.StatusCode.OK, details
    assert memory_used(server) < MEMORY_BOUND, server.describe()
    assert not server.oom_killed()


def test_a_570_byte_layer_bomb_is_refused_naming_the_limit(server, stub):
    bomb = container(policy_header([3, 50_000_000, 4]))
    assert len(bomb) < 600
    code, details = evaluate(stub, eval_pb2.Policy(checkpoint=bomb))
    assert code == grpc.StatusCode.RESOURCE_EXHAUSTED, details
    assert "exceeds the limit of 4096 (max_layer_width)" in details
    code, details = evaluate(stub, eval_pb2.Policy(checkpoint=container(policy_header([3, 4096, 4096, 4]))))
    assert code == grpc.StatusCode.RESOURCE_EXHAUSTED and "(max_parameters)" in details, details
    # Within the limits but without its tensors: refused before the network is zero-filled.
    code, details = evaluate(stub, eval_pb2.Policy(checkpoint=container(policy_header([3, 2000, 2000, 4]))))
    assert code == grpc.StatusCode.INVALID_ARGUMENT, details
    assert "policy.checkpoint: checkpoint: tensor 'actor/w0' is missing" in details
    assert_still_serving(server, stub)


def test_tensors_aliasing_one_byte_range_are_refused(server, stub):
    data = bytes(1_000_000)
    # 1,000 entries over the same megabyte: a 1 MB request that used to be copied 1,000 times.
    aliases = [{"name": f"t{i}", "dtype": "f32", "shape": [250_000], "offset": 0} for i in range(1000)]
    request = container(policy_header([3, 4], aliases), data)
    assert 1_000_000 < len(request) < 1_300_000
    code, details = evaluate(stub, eval_pb2.Policy(checkpoint=request))
    assert code == grpc.StatusCode.INVALID_ARGUMENT, details
    assert "overlap in the data section" in details
    many = [{"name": f"t{i}", "dtype": "f32", "shape": [1], "offset": 0} for i in range(5000)]
    code, details = evaluate(stub, eval_pb2.Policy(checkpoint=container(policy_header([3, 4], many), data)))
    assert code == grpc.StatusCode.RESOURCE_EXHAUSTED, details
    assert "tensor count 5000 exceeds the limit of 1024 (max_tensors)" in details
    assert_still_serving(server, stub)


def test_a_shape_whose_element_count_overflows_is_malformed(server, stub):
    for shape in ([2**62, 2**62, 4], [2**63 - 1, 2], [2**64 - 1]):
        t = [{"name": "actor/w0", "dtype": "f64", "shape": shape, "offset": 0}]
        code, details = evaluate(stub, eval_pb2.Policy(checkpoint=container(policy_header([3, 4], t), bytes(64))))
        assert code == grpc.StatusCode.INVALID_ARGUMENT, details
        assert "overflows 64 bits" in details or "beyond int64" in details, details
        for libstdcxx in ("std::", "basic_string", "vector::", "what()"):
            assert libstdcxx not in details
    assert_still_serving(server, stub)


def test_a_checkpoint_over_the_size_limit_is_refused(server, stub):
    # Over --max-checkpoint-mb's 16 MiB, sent in one message the client allows to be that big.
    channel = grpc.insecure_channel(server.target, options=[("grpc.max_send_message_length", -1)])
    big = eval_pb2_grpc.EvalServiceStub(channel)
    code, details = evaluate(big, eval_pb2.Policy(checkpoint=b"APCKPT01" + bytes(17 << 20)))
    channel.close()
    # gRPC's own receive limit (4 MiB) answers first: RESOURCE_EXHAUSTED either way.
    assert code == grpc.StatusCode.RESOURCE_EXHAUSTED, details
    assert_still_serving(server, stub)


def test_dev_zero_and_paths_outside_the_directory_are_refused_from_their_text(server, stub, runs):
    started = time.monotonic()
    answers = {}
    for path in ("/dev/zero", "/etc/shadow", "/etc/no-such-file", "../outside.apck",
                 "run1/../../outside.apck", str(runs.parent / "outside.apck")):
        code, details = evaluate(stub, eval_pb2.Policy(checkpoint_path=path))
        assert code == grpc.StatusCode.INVALID_ARGUMENT, (path, details)
        assert "must name a file inside the checkpoint directory" in details, details
        answers[path] = details.replace(f"'{path}'", "PATH")
    # Whether a file outside exists or is readable changes nothing in the answer.
    assert answers["/etc/shadow"] == answers["/etc/no-such-file"] == answers["/dev/zero"]
    assert time.monotonic() - started < 10
    assert_still_serving(server, stub)


def test_links_fifos_and_missing_files_inside_get_one_message(server, stub):
    started = time.monotonic()
    for path in ("link_out.apck", "zero.apck", "dir_out/outside.apck", "fifo.apck", "missing.apck",
                 "run1"):
        code, details = evaluate(stub, eval_pb2.Policy(checkpoint_path=path), timeout=10)
        assert code == grpc.StatusCode.INVALID_ARGUMENT, (path, details)
        assert details == f"policy.checkpoint_path: '{path}' {UNREADABLE}"
        for leak in ("Permission denied", "No such file", "errno", "denied"):
            assert leak not in details
    # The FIFO has no writer: a blocking open() would still be waiting.
    assert time.monotonic() - started < 10
    assert_still_serving(server, stub)


def test_a_checkpoint_inside_the_directory_is_evaluated(server, stub, runs):
    for path in ("run1/best_actor.apck", str(runs / "run1" / "best_actor.apck")):
        code, details = evaluate(stub, eval_pb2.Policy(checkpoint_path=path))
        assert code == grpc.StatusCode.OK, details
    code, details = evaluate(stub, eval_pb2.Policy(checkpoint=REAL_ACTOR.read_bytes()))
    assert code == grpc.StatusCode.OK, details
    assert_still_serving(server, stub)
