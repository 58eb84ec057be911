"""Exceptions that carry a server's gRPC status code and message."""
import contextlib

import grpc

_CODES_BY_VALUE = {code.value[0]: code for code in grpc.StatusCode}


class EnvError(RuntimeError):
    """An error answered by the environment server (or the transport to it).

    ``code`` is the ``grpc.StatusCode``; ``message`` is the server's text,
    which names the offending field (e.g. ``steps[0].action: ...``).
    """

    def __init__(self, code, message):
        super().__init__(f"{code.name}: {message}")
        self.code = code
        self.message = message


class InvalidArgumentError(EnvError, ValueError):
    """The server rejected a request field (INVALID_ARGUMENT)."""


def error_from_status(code, message):
    """The exception for a status; ``code`` is a grpc.StatusCode or its int."""
    if not isinstance(code, grpc.StatusCode):
        code = _CODES_BY_VALUE.get(int(code), grpc.StatusCode.UNKNOWN)
    if code == grpc.StatusCode.INVALID_ARGUMENT:
        return InvalidArgumentError(code, message)
    return EnvError(code, message)


@contextlib.contextmanager
def rpc_errors(target=None):
    """Turns grpc.RpcError raised inside the block into EnvError."""
    try:
        yield
    except grpc.RpcError as rpc_error:
        code = rpc_error.code() if hasattr(rpc_error, "code") else grpc.StatusCode.UNKNOWN
        message = rpc_error.details() if hasattr(rpc_error, "details") else str(rpc_error)
        if target is not None and code in (grpc.StatusCode.UNAVAILABLE,
                                           grpc.StatusCode.DEADLINE_EXCEEDED):
            message = f"cannot reach the env server at {target}: {message}"
        raise error_from_status(code, message or "") from rpc_error
