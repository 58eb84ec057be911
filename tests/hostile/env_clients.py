"""Env clients for the hostile tests: each on a connection of its own (the
server schedules fairly across connections), raw health checks, heavy batches."""
import queue
import threading

import grpc

from aeropilot.v1 import env_pb2, env_pb2_grpc

GAINS = (1.2, 0.01, 5.0, -0.25)
_SERVING = b"\x08\x01"  # grpc.health.v1.HealthCheckResponse{status: SERVING}


def channel(target):
    """A channel with its own TCP connection (no subchannel shared with other channels)."""
    return grpc.insecure_channel(target, options=[
        ("grpc.use_local_subchannel_pool", 1),
        ("grpc.max_receive_message_length", -1),
        ("grpc.max_send_message_length", -1),
    ])


def stub(ch):
    return env_pb2_grpc.EnvServiceStub(ch)


def health_check(ch, timeout):
    """grpc.health.v1.Health/Check for "" (raw bytes: no grpc_health package needed); True if SERVING."""
    check = ch.unary_unary("/grpc.health.v1.Health/Check",
                           request_serializer=lambda b: b, response_deserializer=lambda b: b)
    return check(b"", timeout=timeout) == _SERVING


def reset(s, n, substeps=None, timeout=60):
    request = env_pb2.ResetRequest()
    for _ in range(n):
        item = request.episodes.add()
        if substeps is not None:
            item.options.substeps = substeps
    return [e.episode_id for e in s.Reset(request, timeout=timeout).episodes]


def step_request(ids):
    request = env_pb2.StepRequest()
    for i in ids:
        item = request.steps.add()
        item.episode_id = i
        item.action.extend(GAINS)
    return request


class HeavyClient(threading.Thread):
    """Steps `n` episodes of `substeps` with unary Steps until stopped."""

    def __init__(self, target, n, substeps):
        super().__init__(daemon=True)
        self.channel = channel(target)
        self.ids = reset(stub(self.channel), n, substeps)
        self.request = step_request(self.ids)
        self.steps, self.errors = 0, []
        self._halt = threading.Event()

    def run(self):
        s = stub(self.channel)
        while not self._halt.is_set():
            try:
                s.Step(self.request, timeout=120)
                self.steps += 1
            except grpc.RpcError as e:
                self.errors.append(f"{e.code()}: {e.details()}")
                return

    def stop(self):
        self._halt.set()


class HeavySession(threading.Thread):
    """Steps `n` episodes of `substeps` over a Session stream until stopped."""

    def __init__(self, target, n, substeps):
        super().__init__(daemon=True)
        self.channel = channel(target)
        self._requests = queue.SimpleQueue()
        self._responses = stub(self.channel).Session(iter(self._requests.get, None))
        reset = env_pb2.SessionRequest(request_id=1)
        for _ in range(n):
            reset.reset.episodes.add().options.substeps = substeps
        self._requests.put(reset)
        first = next(self._responses)
        assert first.WhichOneof("kind") == "reset", first.error
        self.request = env_pb2.SessionRequest()
        self.request.step.CopyFrom(step_request([e.episode_id for e in first.reset.episodes]))
        self.steps, self.errors = 0, []
        self._halt = threading.Event()

    def run(self):
        try:
            while not self._halt.is_set():
                self.request.request_id = self.steps + 2
                self._requests.put(self.request)
                response = next(self._responses)
                if response.WhichOneof("kind") != "step":
                    self.errors.append(str(response.error))
                    return
                self.steps += 1
        except grpc.RpcError as e:
            self.errors.append(f"{e.code()}: {e.details()}")
        finally:
            self._requests.put(None)

    def stop(self):
        self._halt.set()


class IdleSession:
    """A Session stream that resets `n` episodes and then sends nothing."""

    def __init__(self, target, n):
        self.channel = channel(target)
        self._requests = queue.SimpleQueue()
        self._responses = stub(self.channel).Session(iter(self._requests.get, None))
        self.ids = self.send_reset(n)

    def send_reset(self, n, request_id=1):
        request = env_pb2.SessionRequest(request_id=request_id)
        for _ in range(n):
            request.reset.episodes.add()
        self._requests.put(request)
        response = next(self._responses)
        assert response.WhichOneof("kind") == "reset", response.error
        return [e.episode_id for e in response.reset.episodes]

    def send_step(self, ids, request_id):
        request = env_pb2.SessionRequest(request_id=request_id)
        request.step.CopyFrom(step_request(ids))
        self._requests.put(request)
        return next(self._responses)

    def ending(self):
        """Waits for the stream's end; returns (code, details)."""
        try:
            for _ in self._responses:
                pass
            return grpc.StatusCode.OK, ""
        except grpc.RpcError as e:
            return e.code(), e.details()

    def close(self):
        self._requests.put(None)
        self.channel.close()
