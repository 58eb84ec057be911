"""Unfair service (issue 13, class 8): heavy clients (4096 episodes x 1000
substeps per Step, each on its own connection, unary and Session) must not starve a light
client's single-episode Step, nor health checks with Kubernetes' 1 s probe
deadline, and heavy clients are served evenly. The latencies are printed
(pytest -s) and quoted in docs/hardening.md; the assertions fail only on
starvation (a 1 s deadline missed)."""
import math
import statistics
import time

import grpc
import pytest

from conftest import ENV_SERVER, LimitedServer
from env_clients import HeavyClient, HeavySession, channel, health_check, reset, step_request, stub

HEAVY_SECONDS = 6.0
PROBE_DEADLINE_S = 1.0  # Kubernetes' default gRPC probe timeout


def _ms(values):
    if not values:
        return "none answered"
    values = sorted(values)
    return (f"p50 {1e3 * statistics.median(values):.1f} ms, "
            f"p99 {1e3 * values[math.ceil(0.99 * len(values)) - 1]:.1f} ms, max {1e3 * values[-1]:.1f} ms")


@pytest.mark.parametrize("heavy", [2, 4])
def test_light_steps_and_health_are_served_while_heavy_clients_run(heavy):
    server = LimitedServer(ENV_SERVER, ["--max-episodes", "20000"])
    try:
        # Half unary, half Session streams: both paths hand heavy work to the scheduler.
        heavies = [(HeavyClient if k % 2 == 0 else HeavySession)(server.target, 4096, 1000)
                   for k in range(heavy)]
        light_channel = channel(server.target)
        light = stub(light_channel)
        (episode,) = reset(light, 1)
        health_channel = channel(server.target)
        for h in heavies:
            h.start()
        time.sleep(0.5)  # every heavy client has a Step in the server
        step_latency, health_latency, failures, light_steps = [], [], [], 0
        end = time.monotonic() + HEAVY_SECONDS
        while time.monotonic() < end:
            t = time.monotonic()
            try:
                result = light.Step(step_request([episode]), timeout=PROBE_DEADLINE_S).results[0]
                step_latency.append(time.monotonic() - t)
                light_steps += 1
                if result.truncated:
                    (episode,) = reset(light, 1, timeout=PROBE_DEADLINE_S)
            except grpc.RpcError as e:
                failures.append(f"light Step: {e.code()} {e.details()}")
            t = time.monotonic()
            try:
                assert health_check(health_channel, PROBE_DEADLINE_S)
                health_latency.append(time.monotonic() - t)
            except grpc.RpcError as e:
                failures.append(f"health: {e.code()} {e.details()}")
            time.sleep(0.02)
        for h in heavies:
            h.stop()
        for h in heavies:
            h.join(timeout=60)
        heavy_steps = [h.steps for h in heavies]
        print(f"\n{heavy} heavy clients (4096 x 1000 substeps), {server.memory_mode}: "
              f"light Step {_ms(step_latency)} ({light_steps} steps); "
              f"health {_ms(health_latency)} ({len(health_latency)} checks); "
              f"heavy Steps per client {heavy_steps}; {len(failures)} missed the 1 s deadline; "
              f"{server.describe()}")
        assert not failures, failures[:5]
        assert light_steps >= 20 and len(health_latency) >= 20
        assert all(not h.errors for h in heavies), [h.errors for h in heavies]
        # Every heavy client is served (no starvation among them either).
        assert min(heavy_steps) >= 1, heavy_steps
        assert server.alive(), server.describe()
    finally:
        server.stop()
