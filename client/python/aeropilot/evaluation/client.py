"""The three streaming EvalService calls, with progress on stderr."""
import sys

import grpc

import aeropilot  # noqa: F401
from aeropilot.v1 import env_pb2, eval_pb2, eval_pb2_grpc

_CHANNEL_OPTIONS = [("grpc.max_receive_message_length", -1)]


class EvalError(RuntimeError):
    """A failed call: ``code`` is the grpc.StatusCode, ``message`` the server's text."""

    def __init__(self, call, code, message):
        super().__init__(f"{call}: {code.name}: {message}")
        self.code = code
        self.message = message


class EvalClient:
    def __init__(self, target, timeout_s=None, progress=True):
        self.target = target
        self.timeout_s = timeout_s
        self.progress = progress
        self._channel = grpc.insecure_channel(target, options=_CHANNEL_OPTIONS)
        self._stub = eval_pb2_grpc.EvalServiceStub(self._channel)

    def close(self):
        self._channel.close()

    def _drain(self, call, label, stream):
        result = None
        try:
            for message in stream:
                if message.HasField("progress"):
                    p = message.progress
                    if self.progress:
                        print(f"\r{label}: {p.stage} {p.done}/{p.total}", end="", file=sys.stderr,
                              flush=True)
                else:
                    result = message.result
        except grpc.RpcError as e:
            if self.progress:
                print(file=sys.stderr)
            raise EvalError(call, e.code(), e.details() or "") from e
        if self.progress:
            print(f"\r{label}: {call} done" + " " * 20, file=sys.stderr)
        if result is None:
            raise EvalError(call, grpc.StatusCode.INTERNAL, "the stream ended without a result")
        return result

    def evaluate(self, policy, count=200, seed=0, include_trajectories=False, scenarios=()):
        req = eval_pb2.EvaluateRequest(policy=policy, count=0 if scenarios else count, seed=seed,
                                       include_trajectories=include_trajectories,
                                       scenarios=list(scenarios))
        return self._drain("Evaluate", policy.name,
                           self._stub.Evaluate(req, timeout=self.timeout_s))

    def robustness(self, policy, samples=200, uncertainty=0.4, seed=0,
                   include_trajectories=False):
        req = eval_pb2.RobustnessRequest(policy=policy, samples=samples, uncertainty=uncertainty,
                                         seed=seed, include_trajectories=include_trajectories)
        return self._drain("Robustness", policy.name,
                           self._stub.Robustness(req, timeout=self.timeout_s))

    def margins(self, policy, heights_m=(6000.0, 8000.0, 10000.0), include_responses=True):
        req = eval_pb2.MarginsRequest(policy=policy, heights_m=list(heights_m),
                                      include_responses=include_responses)
        return self._drain("Margins", policy.name,
                           self._stub.Margins(req, timeout=self.timeout_s))


def scenario(alpha0_deg, mach0, h0_m):
    return env_pb2.EpisodeOptions(alpha0_deg=alpha0_deg, mach0=mach0, h0_m=h0_m)
