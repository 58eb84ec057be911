"""Issue 13, class 9: defaults.

3000 idle connections were never closed, and plaintext without a token on
0.0.0.0 started with one log line. Now a connection without calls is closed
after --max-connection-idle-s (set low here), and a server bound beyond
loopback without TLS or a token refuses to start unless --insecure-public,
which it then names loudly in its log.
"""
import re
import resource
import subprocess

import grpc
import pytest

from aeropilot.v1 import env_pb2, env_pb2_grpc
from conftest import ENV_SERVER, EVAL_SERVER, EVAL_SERVER_MEMORY, LimitedServer, wait_for
from raw_grpc import preface_only

IDLE_CONNECTIONS = 3000
IDLE_S = 2
# Memory beyond the idle server's that 3000 connections may hold.
MEMORY_BOUND = 128 << 20


@pytest.fixture(autouse=True)
def enough_descriptors_here():
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if hard < IDLE_CONNECTIONS + 200:
        pytest.skip(f"RLIMIT_NOFILE hard limit {hard} is below {IDLE_CONNECTIONS + 200}")
    resource.setrlimit(resource.RLIMIT_NOFILE, (max(soft, IDLE_CONNECTIONS + 200), hard))


@pytest.mark.parametrize("binary,memory", [(ENV_SERVER, 1 << 30), (EVAL_SERVER, EVAL_SERVER_MEMORY)],
                         ids=["env", "eval"])
def test_idle_connections_are_closed(binary, memory):
    server = LimitedServer(binary, ["--max-connection-idle-s", str(IDLE_S),
                                    "--max-connections", str(IDLE_CONNECTIONS + 100),
                                    "--keepalive-time-s", "3600"],
                           memory_bytes=memory, nofile=IDLE_CONNECTIONS + 500)
    socks = []
    try:
        idle_rss = server.rss_bytes()
        socks = [preface_only(server.target) for _ in range(IDLE_CONNECTIONS)]
        for s in socks:
            s.setblocking(False)
        open_socks = set(range(len(socks)))

        def all_closed():
            for i in list(open_socks):
                try:
                    while True:
                        data = socks[i].recv(1 << 16)
                        if not data:
                            open_socks.discard(i)
                            break
                except BlockingIOError:
                    pass
                except OSError:
                    open_socks.discard(i)
            return not open_socks

        assert server.rss_bytes() - idle_rss < MEMORY_BOUND, server.describe()
        assert wait_for(all_closed, timeout=IDLE_S + 20), (
            f"{len(open_socks)} of {IDLE_CONNECTIONS} idle connections still open; "
            f"{server.describe()}")
        assert server.alive(), server.describe()
        channel = grpc.insecure_channel(server.target)
        health = channel.unary_unary("/grpc.health.v1.Health/Check",
                                     request_serializer=lambda b: b,
                                     response_deserializer=lambda b: b)
        assert health(b"", timeout=5) == b"\x08\x01"
        channel.close()
    finally:
        for s in socks:
            s.close()
        server.stop()


def test_limits_are_published_in_get_spec():
    server = LimitedServer(ENV_SERVER, ["--max-connection-idle-s", "77", "--max-calls", "999",
                                        "--max-streams-per-connection", "33"])
    try:
        channel = grpc.insecure_channel(server.target)
        limits = env_pb2_grpc.EnvServiceStub(channel).GetSpec(env_pb2.GetSpecRequest(),
                                                              timeout=5).limits
        assert (limits.max_connection_idle_s, limits.max_calls,
                limits.max_streams_per_connection) == (77, 999, 33)
        assert limits.max_connections == 1024 and limits.keepalive_time_s == 30
        channel.close()
    finally:
        server.stop()


def start(binary, *args):
    return subprocess.run([str(binary), "--address", "0.0.0.0:0", *args], capture_output=True,
                          text=True, timeout=20, input="")


@pytest.mark.parametrize("binary", [ENV_SERVER, EVAL_SERVER], ids=["env", "eval"])
def test_plaintext_beyond_loopback_needs_insecure_public(binary):
    if not binary.exists():
        pytest.skip(f"{binary} not built")
    refused = start(binary)
    assert refused.returncode != 0
    assert "--address: '0.0.0.0:0' is reachable from other hosts" in refused.stderr + refused.stdout
    assert "--insecure-public" in refused.stderr + refused.stdout

    process = subprocess.Popen([str(binary), "--address", "0.0.0.0:0", "--insecure-public"],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lines = []
        for line in process.stdout:
            lines.append(line)
            if "INSECURE" in line or "listening on" in line and len(lines) > 20:
                break
        text = "".join(lines)
        assert re.search(r"\[warn(ing)?\].*INSECURE: 0\.0\.0\.0:0 is plaintext without a token",
                         text), text
    finally:
        process.terminate()
        process.wait(timeout=20)
