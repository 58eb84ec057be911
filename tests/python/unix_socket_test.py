"""Both servers on a unix: address (their own listener, rpc/listener.h): a real
gRPC client is served, the connection cap holds as on TCP, a stale socket file
is replaced, a live one is not taken over, and SIGTERM removes the file."""
import socket
import subprocess

import grpc
import numpy as np
import pytest

import aeropilot

from conftest import EVAL_SERVER, SERVER, ServerProcess, wait_for
from server_output import ServerOutput

GAINS = np.array([1.2, 0.01, 5.0, -0.25])
SERVING = b"\x08\x01"  # grpc.health.v1.HealthCheckResponse{status: SERVING}


def health(target):
    """The raw grpc.health.v1 Check reply of the server at `target` (b"" request: all services)."""
    with grpc.insecure_channel(target) as channel:
        check = channel.unary_unary("/grpc.health.v1.Health/Check")
        return check(b"", timeout=10)


@pytest.fixture
def socket_path(tmp_path):
    return tmp_path / "server.sock"


def test_env_server_serves_a_client_and_removes_its_socket(socket_path):
    if not SERVER.exists():
        pytest.skip(f"{SERVER} not built")
    server = ServerProcess(address=f"unix:{socket_path}")
    try:
        assert server.target == f"unix:{socket_path}"
        assert socket_path.is_socket()
        with aeropilot.AirframeEnv(server.target, transport="session") as env:
            env.reset(seed=7)
            _, reward, _, _, _ = env.step(GAINS)
            assert np.isfinite(reward)
        assert health(server.target) == SERVING
    finally:
        code = server.stop()
    assert code == 0, "".join(server.output)
    assert not socket_path.exists(), "the socket file outlived a clean shutdown"


def test_unix_connections_are_capped(socket_path):
    if not SERVER.exists():
        pytest.skip(f"{SERVER} not built")
    server = ServerProcess(["--max-connections", "1"], address=f"unix:{socket_path}")
    try:
        held = socket.socket(socket.AF_UNIX)
        held.connect(str(socket_path))
        extra = socket.socket(socket.AF_UNIX)
        extra.settimeout(10)
        extra.connect(str(socket_path))
        # Past the cap: accepted and closed at once (end of stream, no HTTP/2 frames).
        assert extra.recv(64) == b""
        extra.close()
        held.close()
        # The held connection's end frees its place.
        assert wait_for(lambda: _serves(server.target), timeout=10), "".join(server.output)
    finally:
        assert server.stop() == 0, "".join(server.output)


def _serves(target):
    try:
        return health(target) == SERVING
    except grpc.RpcError:
        return False


def test_stale_socket_file_is_replaced_and_a_live_one_kept(socket_path):
    if not SERVER.exists():
        pytest.skip(f"{SERVER} not built")
    stale = socket.socket(socket.AF_UNIX)
    stale.bind(str(socket_path))  # a server that died: the file without a listener
    stale.close()
    server = ServerProcess(address=f"unix:{socket_path}")
    try:
        assert health(server.target) == SERVING
        second = subprocess.run([str(SERVER), "--address", f"unix:{socket_path}"],
                                capture_output=True, text=True, timeout=30)
        assert second.returncode != 0
        assert "a server is listening on it" in second.stdout + second.stderr
        assert health(server.target) == SERVING, "the second server took the first one's socket"
    finally:
        assert server.stop() == 0, "".join(server.output)
    assert not socket_path.exists()


def test_eval_server_serves_a_client_and_removes_its_socket(socket_path):
    if not EVAL_SERVER.exists():
        pytest.skip(f"{EVAL_SERVER} not built")
    proc = subprocess.Popen([str(EVAL_SERVER), "--address", f"unix:{socket_path}"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    output = ServerOutput(proc)
    try:
        target = output.wait_listening(20)
        assert target == f"unix:{socket_path}", output.text()
        assert health(target) == SERVING
    finally:
        proc.terminate()
        code = proc.wait(timeout=30)
        output.join()
    assert code == 0, output.text()
    assert not socket_path.exists(), "the socket file outlived a clean shutdown"
