"""The gRPC channel and stub to an environment server."""
import grpc

from aeropilot.v1 import env_pb2_grpc

# Large vector batches exceed gRPC's 4 MiB default; the server enforces its own limit.
_CHANNEL_OPTIONS = [
    ("grpc.max_receive_message_length", -1),
    ("grpc.max_send_message_length", -1),
]


def open_channel(target):
    """An insecure channel (the service runs on loopback or a private network)."""
    return grpc.insecure_channel(target, options=_CHANNEL_OPTIONS)


def env_stub(channel):
    return env_pb2_grpc.EnvServiceStub(channel)
