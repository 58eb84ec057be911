"""Issue 13, class 5: EMFILE.

After one "too many open files" on accept, gRPC 1.51's listener never
accepted again, even once the connections that caused it were gone. The
servers now accept themselves (rpc/listener.h): connections are capped below
RLIMIT_NOFILE minus --fd-reserve, and if accept still meets EMFILE a reserve
descriptor is given up to take the connection off the queue and close it.
Each case lowers RLIMIT_NOFILE of the server, floods it with connections,
then closes them and checks that a new client connects and is served, and
that a client connected before the flood was served throughout.
"""
import resource
import socket

import grpc
import pytest

from aeropilot.v1 import env_pb2, env_pb2_grpc
from conftest import ENV_SERVER, EVAL_SERVER, EVAL_SERVER_MEMORY, LimitedServer, wait_for
from raw_grpc import preface_only

NOFILE = 128
FLOOD = 400


def check_health(channel, timeout=3):
    """grpc.health.v1.Health/Check over a generic unary call (no stubs needed)."""
    check = channel.unary_unary("/grpc.health.v1.Health/Check",
                                request_serializer=lambda b: b, response_deserializer=lambda b: b)
    try:
        return check(b"", timeout=timeout) == b"\x08\x01"  # status: SERVING
    except grpc.RpcError:
        return False


def new_client_served(target):
    channel = grpc.insecure_channel(target)
    try:
        return check_health(channel, timeout=2)
    finally:
        channel.close()


def open_flood(target, n):
    socks = []
    for _ in range(n):
        try:
            socks.append(preface_only(target))
        except OSError:
            break
    return socks


@pytest.fixture(autouse=True)
def enough_descriptors_here():
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (max(soft, min(hard, 8192)), hard))


@pytest.mark.parametrize("binary,memory", [(ENV_SERVER, 1 << 30), (EVAL_SERVER, EVAL_SERVER_MEMORY)],
                         ids=["env", "eval"])
@pytest.mark.parametrize("reserve", [64, 0], ids=["capped", "reserve-descriptor"])
def test_listener_recovers_after_descriptors_run_out(binary, memory, reserve):
    # reserve 0 and a cap above the limit: accept() itself meets EMFILE.
    server = LimitedServer(binary, ["--fd-reserve", str(reserve), "--max-connections", "100000"],
                           memory_bytes=memory, nofile=NOFILE)
    try:
        before = grpc.insecure_channel(server.target)
        assert check_health(before)
        flood = open_flood(server.target, FLOOD)
        # The flood is over the limit: some of it is closed by the server.
        def closed_by_server():
            n = 0
            for s in flood:
                s.setblocking(False)
                try:
                    if s.recv(1 << 16) == b"":
                        n += 1
                except BlockingIOError:
                    pass
                except OSError:
                    n += 1
            return n
        assert wait_for(lambda: closed_by_server() >= FLOOD - NOFILE, timeout=15), server.describe()
        assert server.alive(), server.describe()
        assert check_health(before), "a connection made before the flood stopped being served"
        # The listener closes a refused connection before it logs the refusal,
        # so a client can see the close first: wait for the line.
        expected = "Too many open files" if reserve == 0 else "refusing new ones"
        assert wait_for(lambda: expected in server.log(), timeout=10), server.log()[-2000:]
        for s in flood:
            s.close()
        # A new client connects and is served again.
        assert wait_for(lambda: new_client_served(server.target), timeout=15), (
            server.describe() + "\n" + server.log()[-2000:])
        if binary == ENV_SERVER:
            stub = env_pb2_grpc.EnvServiceStub(grpc.insecure_channel(server.target))
            assert len(stub.Reset(env_pb2.ResetRequest(episodes=[env_pb2.ResetRequest.Item()]),
                                  timeout=5).episodes) == 1
        before.close()
    finally:
        server.stop()
