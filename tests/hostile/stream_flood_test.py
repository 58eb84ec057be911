"""Issue 13, class 4: stream floods.

About 32k idle Session streams (33 KiB each) killed a 1 GiB env server, and
unauthenticated grpc.health.v1.Health/Watch streams on a token-protected
server (17 KiB each) killed it in 11 s. Now streams are bounded per
connection (HTTP/2 SETTINGS_MAX_CONCURRENT_STREAMS, --max-streams-per-
connection) and per server (--max-calls, of which --max-health-watches
Watch streams): a stream past the server's bound ends RESOURCE_EXHAUSTED
naming the flag, and the server goes on serving other clients.
"""
import grpc
import pytest

from aeropilot.v1 import env_pb2, env_pb2_grpc
from conftest import ENV_SERVER, EVAL_SERVER, EVAL_SERVER_MEMORY, LimitedServer, wait_for
from raw_grpc import RawConnection, pump_all

TOKEN = "hostile-stream-flood-token-0123456789"
WATCH = "/grpc.health.v1.Health/Watch"
CHECK = "/grpc.health.v1.Health/Check"
# Memory the flooded server may hold beyond its idle size (it died at 1 GiB).
MEMORY_BOUND = 200 << 20


def flood(target, method, streams, per_connection, token=None, request=b""):
    """Opens `streams` streams of `method` (request sent, stream left open)."""
    connections = []
    while streams > 0:
        c = RawConnection(target, window=65535, token=token)
        if not connections:
            c.pump(0.2)  # the server's SETTINGS
        n = min(streams, per_connection)
        for _ in range(n):
            c.start_call(method, request, end_stream=method == WATCH)
        streams -= n
        connections.append(c)
    return connections


def refused(connections):
    pump_all(connections, 0.05)
    return sum(len(c.refused()) for c in connections)


def health_watch_request():
    return b""  # HealthCheckRequest{service: ""}


@pytest.mark.parametrize("binary,memory", [(ENV_SERVER, 1 << 30), (EVAL_SERVER, EVAL_SERVER_MEMORY)],
                         ids=["env", "eval"])
def test_health_watch_flood_on_a_token_server_is_refused(binary, memory):
    watches = 64
    server = LimitedServer(binary, ["--auth-token", TOKEN, "--max-health-watches", str(watches),
                                    "--max-calls", "512"], memory_bytes=memory)
    try:
        idle_rss = server.rss_bytes()
        attack = 2000
        connections = flood(server.target, WATCH, attack, 100)
        assert wait_for(lambda: refused(connections) >= attack - watches, timeout=20), (
            f"{refused(connections)} of {attack} refused; {server.describe()}")
        messages = [m for c in connections for m in c.refused().values()]
        assert all("--max-health-watches" in m for m in messages), messages[:3]
        assert server.alive(), server.describe()
        assert server.rss_bytes() - idle_rss < MEMORY_BOUND, server.describe()
        # Health Check (a probe) and the token's clients still work.
        probe = RawConnection(server.target, window=65535)
        probe.pump(0.1)
        s = probe.start_call(CHECK)
        assert wait_for(lambda: probe.pump(0.05) or s in probe.status, timeout=5)
        assert probe.status[s][0] == 0, probe.status[s]
        probe.close()
        if binary == ENV_SERVER:
            channel = grpc.insecure_channel(server.target)
            stub = env_pb2_grpc.EnvServiceStub(channel)
            spec = stub.GetSpec(env_pb2.GetSpecRequest(), timeout=5,
                                metadata=[("authorization", f"Bearer {TOKEN}")])
            assert spec.limits.max_health_watches == watches
            channel.close()
        for c in connections:
            c.close()
        assert server.alive() and not server.oom_killed(), server.describe()
    finally:
        server.stop()


def test_idle_session_flood_is_refused_past_max_calls():
    max_calls, per_connection = 2048, 128
    server = LimitedServer(ENV_SERVER, ["--max-calls", str(max_calls),
                                        "--max-streams-per-connection", str(per_connection)])
    try:
        idle_rss = server.rss_bytes()
        attack = 32 * 1024  # the figure
        connections = flood(server.target, "/aeropilot.v1.EnvService/Session", attack,
                            per_connection)
        assert connections[0].remote_max_streams == per_connection
        assert wait_for(lambda: refused(connections) >= attack - max_calls, timeout=30), (
            f"{refused(connections)} of {attack} refused; {server.describe()}")
        messages = [m for c in connections for m in c.refused().values()]
        assert all("--max-calls" in m for m in messages), messages[:3]
        assert server.alive(), server.describe()
        assert server.rss_bytes() - idle_rss < MEMORY_BOUND, server.describe()
        # Another client is refused a stream while the server is full, with
        # the limit named, and served once the idle streams are gone.
        channel = grpc.insecure_channel(server.target)
        stub = env_pb2_grpc.EnvServiceStub(channel)
        with pytest.raises(grpc.RpcError) as busy:
            stub.GetSpec(env_pb2.GetSpecRequest(), timeout=5)
        assert busy.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
        assert "--max-calls" in busy.value.details()
        for c in connections:
            c.close()
        assert wait_for(lambda: _get_spec_ok(stub), timeout=10), server.describe()
        assert server.alive() and not server.oom_killed(), server.describe()
        channel.close()
    finally:
        server.stop()


def _get_spec_ok(stub):
    try:
        return stub.GetSpec(env_pb2.GetSpecRequest(), timeout=2).limits.max_calls > 0
    except grpc.RpcError:
        return False
