"""A Session stream: reset/step/close messages over one bidirectional call.

Episodes created on the stream belong to it and are freed by the server when
the stream ends. Requests are answered in order, one response each, so
several requests may be sent before their responses are read (pipelining).
"""
import queue
import threading

import grpc

from aeropilot.errors import EnvError, error_from_status, rpc_errors
from aeropilot.v1 import env_pb2

_END = object()  # ends the request iterator: half-closes the stream


class SessionStream:
    """One open Session call on ``stub``; not thread-safe (one user at a time)."""

    def __init__(self, stub, target=None):
        self._target = target
        self._requests = queue.SimpleQueue()
        self._responses = stub.Session(iter(self._requests.get, _END))
        self._next_id = 1
        self._pending = []  # request ids sent and not yet answered, in order
        self._closed = False

    def send(self, kind, message):
        """Sends a request (kind: "reset", "step", "close" or "spec"); returns its id."""
        request = env_pb2.SessionRequest()
        getattr(request, kind).CopyFrom(message)
        return self.send_request(request)

    def send_request(self, request):
        """Sends a SessionRequest built by the caller (no copy; its request_id
        is set here); returns its id."""
        if self._closed:
            raise EnvError(grpc.StatusCode.CANCELLED, "the session stream is closed")
        request_id = self._next_id
        self._next_id += 1
        request.request_id = request_id
        self._requests.put(request)
        self._pending.append(request_id)
        return request_id

    def receive(self):
        """The next response's payload, or an EnvError (returned, not raised)
        if the server answered that request with an in-band error. A failure
        of the stream itself is raised as EnvError."""
        expected = self._pending.pop(0)
        with rpc_errors(self._target):
            try:
                response = next(self._responses)
            except StopIteration:
                self._closed = True
                raise EnvError(grpc.StatusCode.UNAVAILABLE,
                               "the server ended the session stream") from None
        if response.request_id != expected:
            raise EnvError(grpc.StatusCode.INTERNAL,
                           f"session response for request {response.request_id}, "
                           f"expected {expected}")
        kind = response.WhichOneof("kind")
        if kind == "error":
            return error_from_status(response.error.code, response.error.message)
        return getattr(response, kind)

    def call(self, kind, message):
        """send() then receive(); raises the server's error."""
        self.send(kind, message)
        result = self.receive()
        if isinstance(result, EnvError):
            raise result
        return result

    def close(self, timeout=5.0):
        """Half-closes the stream and waits (at most ``timeout`` s) for the
        server to end it, then cancels it; its episodes are freed."""
        if self._closed:
            return
        self._closed = True
        self._requests.put(_END)
        ended = threading.Event()
        self._responses.add_done_callback(lambda _call: ended.set())
        if not ended.wait(timeout):
            self._responses.cancel()
