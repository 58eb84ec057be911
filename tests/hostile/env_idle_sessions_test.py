"""Idle Session streams (issue 13, class 9): four streams holding 4096
episodes each fill a server of 16384 and then send nothing. Another client
is refused only until the streams have been idle session-reclaim-idle-s (the
refusal names the limit); then the idle streams are ended (RESOURCE_EXHAUSTED
naming the setting), their episodes freed, and the client is served. An
active stream is never reclaimed; any stream idle session-idle-timeout-s is
ended (UNAVAILABLE naming the setting)."""
import time

import grpc
import pytest

from conftest import ENV_SERVER, LimitedServer, wait_for
from env_clients import IdleSession, channel, reset, stub
from aeropilot.v1 import env_pb2

RECLAIM_S = 4.0  # long enough for the four streams to be set up and the refusal seen first


def _live(s):
    return s.Stats(env_pb2.StatsRequest(), timeout=5).live_episodes


def test_idle_sessions_cannot_lock_other_clients_out():
    server = LimitedServer(ENV_SERVER, ["--session-reclaim-idle-s", str(RECLAIM_S),
                                        "--session-idle-timeout-s", "inf"])
    try:
        started = time.monotonic()
        idle = [IdleSession(server.target, 4096) for _ in range(3)]
        active = IdleSession(server.target, 4096)
        other = stub(channel(server.target))
        assert _live(other) == 16384
        if time.monotonic() - started < RECLAIM_S - 0.5:
            with pytest.raises(grpc.RpcError) as full:
                reset(other, 1, timeout=5)
            assert full.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
            assert "max-episodes" in full.value.details()
            assert "session-reclaim-idle-s" in full.value.details()
        # The active stream keeps stepping; the three others stay silent.
        request_id = 2
        deadline = time.monotonic() + RECLAIM_S + 0.5
        while time.monotonic() < deadline:
            response = active.send_step(active.ids[:8], request_id)
            assert response.WhichOneof("kind") == "step", response.error
            request_id += 1
            time.sleep(0.2)
        (fresh,) = reset(other, 1, timeout=5)
        assert fresh != 0
        for stream in idle:
            code, details = stream.ending()
            assert code == grpc.StatusCode.RESOURCE_EXHAUSTED, (code, details)
            assert "session-reclaim-idle-s" in details
        response = active.send_step(active.ids[:8], request_id)
        assert response.WhichOneof("kind") == "step", response.error
        assert _live(other) == 4096 + 1
        for stream in idle:
            stream.close()
        active.close()
        assert wait_for(lambda: _live(other) == 1, timeout=10)
        assert server.alive(), server.describe()
    finally:
        server.stop()


def test_a_silent_session_expires_and_frees_its_episodes():
    server = LimitedServer(ENV_SERVER, ["--session-idle-timeout-s", "1"])
    try:
        silent = IdleSession(server.target, 4096)
        other = stub(channel(server.target))
        assert _live(other) == 4096
        code, details = silent.ending()
        assert code == grpc.StatusCode.UNAVAILABLE, (code, details)
        assert "session-idle-timeout-s" in details
        assert _live(other) == 0
        rss = server.rss_bytes()
        assert rss < 512 << 20, server.describe()
        silent.close()
    finally:
        server.stop()
