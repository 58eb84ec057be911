"""Work that ignores deadlines, and unbounded trajectories, against the eval server
(issue 13, classes 6 and 7).

The eval servers run under the manifests' 2 GiB memory limit. With the default limits the
70 s episode of the issue (max_steps 100,000 x substeps 1,000) and requests for gigabytes of
trajectories are refused before any work (RESOURCE_EXHAUSTED naming the limit); with the
per-episode limit raised so that the episode runs, a 1 s deadline stops it (the server's
CPU stops within about a second) and SIGTERM stops the server within the pod's 20 s grace
with the manifests' --drain-s 5 --shutdown-grace-s 10. Afterwards each server still serves
another client and its memory is under MEMORY_BOUND.
"""
import os
import threading
import time

import grpc
import pytest

import aeropilot  # noqa: F401  (puts the generated stubs on the path)
from aeropilot.v1 import env_pb2, eval_pb2, eval_pb2_grpc
from conftest import EVAL_SERVER, EVAL_SERVER_MEMORY, LimitedServer, wait_for

MEMORY_BOUND = 256 << 20
POD_GRACE_S = 20  # deploy/k8s/eval-server.yaml terminationGracePeriodSeconds
MANIFEST_SHUTDOWN = ["--drain-s", "5", "--shutdown-grace-s", "10"]
LONG = env_pb2.EpisodeOptions(max_steps=100_000, substeps=1000)  # about 70 s of one core
# Zero gains: the airframe flies all 100,000 steps (the baseline's diverges after a few
# thousand), so the episode really runs that long.
STILL = eval_pb2.Policy(constant_gains=eval_pb2.GainVector())
RAISED = ["--max-episode-substeps", "100000000", "--max-request-substeps", "1000000000"]


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def call(stub, request, method="Evaluate", timeout=30, on_progress=None):
    """(status code, details, final result message or None)."""
    result = None
    try:
        for r in getattr(stub, method)(request, timeout=timeout):
            if r.HasField("progress"):
                if on_progress:
                    on_progress()
            else:
                result = r.result
        return grpc.StatusCode.OK, "", result
    except grpc.RpcError as e:
        return e.code(), e.details(), None


def baseline():
    return eval_pb2.Policy(baseline=eval_pb2.BaselinePolicy())


def assert_still_serving(server):
    assert server.alive(), server.describe() + "\n" + server.log()
    with grpc.insecure_channel(server.target) as channel:
        code, details, _ = call(eval_pb2_grpc.EvalServiceStub(channel),
                                eval_pb2.EvaluateRequest(policy=baseline(), count=2))
    assert code == grpc.StatusCode.OK, details
    assert server.rss_bytes() < MEMORY_BOUND, server.describe()
    assert not server.oom_killed(), server.describe()


@pytest.fixture(scope="module")
def default_server():
    s = LimitedServer(EVAL_SERVER, memory_bytes=EVAL_SERVER_MEMORY)
    yield s
    assert s.stop() == 0, s.log()


def test_the_70s_episode_and_too_much_work_are_refused_naming_the_limit(default_server):
    with grpc.insecure_channel(default_server.target) as channel:
        stub = eval_pb2_grpc.EvalServiceStub(channel)
        code, details, _ = call(stub, eval_pb2.EvaluateRequest(policy=STILL, count=1, defaults=LONG))
        assert code == grpc.StatusCode.RESOURCE_EXHAUSTED, details
        assert details == ("defaults: max_steps 100000 x substeps 1000 = 100000000 substeps exceed "
                           "this server's limit of 10000000 per episode (max_episode_substeps, "
                           "--max-episode-substeps)")
        scenarios = [env_pb2.EpisodeOptions(max_steps=200), LONG]
        code, details, _ = call(stub, eval_pb2.EvaluateRequest(policy=baseline(), scenarios=scenarios))
        assert code == grpc.StatusCode.RESOURCE_EXHAUSTED and details.startswith("scenarios[1]: "), details
        # Each episode within its limit, the request over its own: 100 x 100,000 x 50.
        wide = env_pb2.EpisodeOptions(max_steps=100_000, substeps=50)
        code, details, _ = call(stub, eval_pb2.EvaluateRequest(policy=baseline(), count=100, defaults=wide))
        assert code == grpc.StatusCode.RESOURCE_EXHAUSTED, details
        assert "over this server's limit of 200000000 per request (max_request_substeps" in details
        robust = eval_pb2.RobustnessRequest(policy=baseline(), samples=100, scenarios=[wide])
        code, details, _ = call(stub, robust, method="Robustness")
        assert code == grpc.StatusCode.RESOURCE_EXHAUSTED and details.startswith("samples: "), details
    assert_still_serving(default_server)


@pytest.mark.parametrize("episodes", [40, 100])
def test_long_trajectories_are_refused_before_the_work(default_server, episodes):
    # 40 such episodes held 1.9 GB before failing at send time; 100 OOM-killed the server.
    options = env_pb2.EpisodeOptions(max_steps=100_000, substeps=1)
    request = eval_pb2.EvaluateRequest(policy=baseline(), count=episodes, defaults=options,
                                       include_trajectories=True)
    cpu = cpu_seconds(default_server.process.pid)
    with grpc.insecure_channel(default_server.target) as channel:
        code, details, _ = call(eval_pb2_grpc.EvalServiceStub(channel), request, timeout=10)
    assert code == grpc.StatusCode.RESOURCE_EXHAUSTED, details
    assert "over this server's limit of 67108864 (max_trajectory_bytes, --max-trajectory-mb)" in details
    assert details.startswith(f"include_trajectories: {episodes} episodes of {episodes * 100_001} recorded states")
    # Refused from the counts: no episode ran.
    assert cpu_seconds(default_server.process.pid) - cpu < 1.0
    assert_still_serving(default_server)


def test_trajectories_within_the_limit_fit_the_estimate(default_server):
    request = eval_pb2.EvaluateRequest(policy=baseline(), count=3, include_trajectories=True,
                                       defaults=env_pb2.EpisodeOptions(max_steps=300))
    with grpc.insecure_channel(default_server.target) as channel:
        code, details, result = call(eval_pb2_grpc.EvalServiceStub(channel), request)
    assert code == grpc.StatusCode.OK, details
    states = sum(len(e.trajectory.states) for e in result.episodes)
    assert states == 3 * 301
    # The estimate is an upper bound: no more than the bytes per step it charges (about 160).
    assert sum(e.trajectory.ByteSize() for e in result.episodes) <= states * 170


@pytest.fixture(scope="module")
def raised_server():
    s = LimitedServer(EVAL_SERVER, [*RAISED, *MANIFEST_SHUTDOWN], memory_bytes=EVAL_SERVER_MEMORY)
    yield s
    s.stop()


def test_a_1s_deadline_stops_a_70s_episode(raised_server):
    pid = raised_server.process.pid
    request = eval_pb2.EvaluateRequest(policy=STILL, count=1, defaults=LONG)
    started = time.monotonic()
    with grpc.insecure_channel(raised_server.target) as channel:
        code, details, _ = call(eval_pb2_grpc.EvalServiceStub(channel), request, timeout=1)
    assert code == grpc.StatusCode.DEADLINE_EXCEEDED, details
    assert time.monotonic() - started < 3
    # The server's work stops too (it kept a core busy for 69 s): within a second of the
    # deadline its CPU use is back to idle.
    time.sleep(1.0)
    before = cpu_seconds(pid)
    time.sleep(1.0)
    assert cpu_seconds(pid) - before < 0.2, "the episode still runs after its deadline"
    assert_still_serving(raised_server)


def test_a_cancelled_70s_episode_stops(raised_server):
    pid = raised_server.process.pid
    with grpc.insecure_channel(raised_server.target) as channel:
        calls = eval_pb2_grpc.EvalServiceStub(channel).Evaluate(
            eval_pb2.EvaluateRequest(policy=STILL, count=1, defaults=LONG))
        next(calls)  # the first Progress: the episode runs
        calls.cancel()
    time.sleep(1.0)
    before = cpu_seconds(pid)
    time.sleep(1.0)
    assert cpu_seconds(pid) - before < 0.2, "the episode still runs after its call was cancelled"
    assert_still_serving(raised_server)


def test_sigterm_during_a_70s_episode_stops_within_the_pod_grace(raised_server):
    outcome = {}
    running = threading.Event()

    def long_call():
        with grpc.insecure_channel(raised_server.target) as channel:
            outcome["code"], outcome["details"], _ = call(
                eval_pb2_grpc.EvalServiceStub(channel),
                eval_pb2.EvaluateRequest(policy=STILL, count=1, defaults=LONG),
                timeout=120, on_progress=running.set)

    caller = threading.Thread(target=long_call)
    caller.start()
    assert running.wait(10), raised_server.log()
    started = time.monotonic()
    raised_server.process.terminate()
    try:
        code = raised_server.process.wait(timeout=POD_GRACE_S)
    except Exception:
        pytest.fail("SIGTERM: the server was still running after the pod's 20 s grace:\n" + raised_server.log())
    stopped_after = time.monotonic() - started
    caller.join(10)
    assert code == 0, raised_server.log()
    # --drain-s 5 then --shutdown-grace-s 10 cancel the call; the episode stops at once.
    assert stopped_after < 5 + 10 + 3, stopped_after
    assert outcome.get("code") in (grpc.StatusCode.CANCELLED, grpc.StatusCode.UNAVAILABLE), outcome
    assert not raised_server.oom_killed()
