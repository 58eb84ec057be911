"""Issue 13, class 3: a client that never opens its HTTP/2 flow-control window.

Its responses cannot leave the server, which used to keep every one of them:
380 Resets of 4096 episodes (about 7.7 MB sent) OOM-killed a 1 GiB env server
in 4 s. Now the response bytes waiting for a connection are bounded
(--max-unsent-bytes-per-connection, and --max-unsent-bytes for all together):
a response past the bound is not kept and its call ends RESOURCE_EXHAUSTED,
while other clients are served as before.
"""
import grpc
import pytest

from aeropilot.v1 import env_pb2, env_pb2_grpc
from conftest import ENV_SERVER, LimitedServer, wait_for
from raw_grpc import RawConnection, pump_all

PER_CONNECTION = 8 << 20
TOTAL = 24 << 20
EPISODES = 4096
ATTACK_CALLS = 380   # the issue's figure, over 4 connections of 95 streams
STREAMS = 95
# What the server may hold beyond its idle size while attacked (it was
# OOM-killed at 1 GiB before): the unsent budget (24 MiB) counts serialized
# bytes, and each held call also keeps its response message (about 4x that):
# ~120 MiB. Responses refused at send time were built first and freed, and
# glibc keeps freed heap up to its trim threshold in each of its arenas
# (server/env ConfigureProcess: 128 MiB, 4 arenas on 2 cores): up to 512 MiB
# more, reused by the next allocations rather than grown.
MEMORY_BOUND = 700 << 20


def reset_request(ids):
    return env_pb2.ResetRequest(episodes=[env_pb2.ResetRequest.Item(episode_id=i) for i in ids])


@pytest.fixture()
def server():
    s = LimitedServer(ENV_SERVER, [
        "--max-message-bytes", str(4 << 20),
        "--max-unsent-bytes-per-connection", str(PER_CONNECTION),
        "--max-unsent-bytes", str(TOTAL),
        "--threads", "1"])
    yield s
    s.stop()


def test_unread_responses_are_bounded_and_refused(server):
    channel = grpc.insecure_channel(server.target)
    stub = env_pb2_grpc.EnvServiceStub(channel)
    # Episodes the attacker re-initialises: each Reset answers 4096 results.
    created = stub.Reset(env_pb2.ResetRequest(episodes=[env_pb2.ResetRequest.Item()] * EPISODES))
    ids = [r.episode_id for r in created.episodes]
    response_bytes = created.ByteSize()
    assert response_bytes > 200_000, response_bytes  # the attack needs big responses
    request = reset_request(ids).SerializeToString()
    idle_rss = server.rss_bytes()

    attackers, refused = [], {}

    def attack(connections):
        for _ in range(connections):
            c = RawConnection(server.target, window=0)
            c.pump(0.2)
            attackers.append(c)
        for c in attackers:
            for _ in range(STREAMS):
                c.start_call("/aeropilot.v1.EnvService/Reset", request)

    def answered(expected_held):
        def check():
            pump_all(attackers, 0.05)
            for i, c in enumerate(attackers):
                refused[i] = c.refused()
            calls = sum(c.conn.highest_outbound_stream_id // 2 + 1 for c in attackers)
            return sum(len(r) for r in refused.values()) >= calls - expected_held
        return check

    # The issue's 380 calls, then as many again on the same connections (a
    # connection that was refused a response while holding unread bytes gets
    # no new call run).
    held = TOTAL // response_bytes + 1
    attack(ATTACK_CALLS // STREAMS)
    assert wait_for(answered(held), timeout=20), (
        f"refused {sum(len(r) for r in refused.values())}; {server.describe()}")
    assert server.rss_bytes() - idle_rss < MEMORY_BOUND, server.describe()
    attack(0)
    assert wait_for(answered(held), timeout=20), server.describe()

    # Each connection keeps at most its budget; the rest is refused, naming
    # the bound that was reached.
    for c in attackers:
        kept = len(c.conn.streams) - len(c.refused())
        assert kept * response_bytes <= PER_CONNECTION, kept
    messages = [m for r in refused.values() for m in r.values()]
    assert any("--max-unsent-bytes-per-connection" in m for m in messages), messages[:3]
    assert any("(--max-unsent-bytes " in m for m in messages), messages[-3:]
    assert any("read them first" in m for m in messages), messages[-3:]

    # The server is alive, bounded, and serves another client meanwhile.
    assert server.alive(), server.describe()
    assert server.rss_bytes() - idle_rss < MEMORY_BOUND, server.describe()
    spec = stub.GetSpec(env_pb2.GetSpecRequest(), timeout=5)
    assert spec.limits.max_unsent_bytes_per_connection == PER_CONNECTION
    assert spec.limits.max_unsent_bytes == TOTAL
    step = stub.Reset(env_pb2.ResetRequest(episodes=[env_pb2.ResetRequest.Item()]), timeout=5)
    assert len(step.episodes) == 1

    # Once the attackers go, their budget is free again: a full-size
    # response goes out to a well-behaved client.
    for c in attackers:
        c.close()
    assert wait_for(lambda: len(stub.Reset(reset_request(ids), timeout=10).episodes) == EPISODES,
                    timeout=10)
    assert server.alive() and not server.oom_killed(), server.describe()
    channel.close()



# At the defaults (no transport flags) the same 380 calls OOM-killed the
# 1 GiB server in about 3 s before (p1-base, measured here: peak 1024 MiB,
# oom_kill 1); now a budget of 256 MiB (serialized bytes plus the messages
# they came from) is held and the rest refused.
DEFAULT_PEAK_BOUND = 768 << 20


def test_the_issues_attack_at_the_default_limits():
    server = LimitedServer(ENV_SERVER, ["--threads", "1"])
    try:
        channel = grpc.insecure_channel(server.target)
        stub = env_pb2_grpc.EnvServiceStub(channel)
        created = stub.Reset(env_pb2.ResetRequest(episodes=[env_pb2.ResetRequest.Item()] * EPISODES))
        request = reset_request([r.episode_id for r in created.episodes]).SerializeToString()
        attackers = []
        for _ in range(ATTACK_CALLS // STREAMS):
            c = RawConnection(server.target, window=0)
            c.pump(0.2)
            for _ in range(STREAMS):
                c.start_call("/aeropilot.v1.EnvService/Reset", request)
            attackers.append(c)

        def refused():
            pump_all(attackers, 0.1)
            return sum(len(c.refused()) for c in attackers)
        # 256 MiB at about 2.7 MB a response (0.98 MB serialized + 1.7 MB
        # SpaceUsedLong): about 95 of the 380 are kept.
        assert wait_for(lambda: refused() >= ATTACK_CALLS - 120, timeout=30), (
            f"{refused()} refused; {server.describe()}")
        assert server.alive() and not server.oom_killed(), server.describe()
        peak = server.cgroup.peak_bytes() if server.cgroup.usable else None
        assert (peak if peak is not None else server.rss_bytes()) < DEFAULT_PEAK_BOUND, (
            f"peak {peak}; {server.describe()}")
        assert stub.GetSpec(env_pb2.GetSpecRequest(), timeout=5).limits.max_unsent_bytes == 256 << 20
        for c in attackers:
            c.close()
        channel.close()
    finally:
        server.stop()
