"""A unary Step whose deadline passes before it runs is not applied (issue
13, class 6): the server has one runner for heavy requests, a heavy client
holds it for well over a second, and a second client's Step (heavy enough to
need a runner) with a 0.3 s deadline waits behind it. It fails with
DEADLINE_EXCEEDED and its episodes' step counts are unchanged."""
import time

import grpc
import pytest

from conftest import ENV_SERVER, LimitedServer, wait_for
from env_clients import HeavyClient, channel, reset, step_request, stub


def test_a_step_whose_deadline_passed_while_queued_is_not_applied():
    server = LimitedServer(ENV_SERVER, ["--threads", "1", "--request-threads", "1"])
    try:
        ch = channel(server.target)
        s = stub(ch)
        ids = reset(s, 2048, substeps=2)  # 4096 substeps: over the inline budget
        heavy = HeavyClient(server.target, 4096, 1000)  # ~1 s or more per Step on one worker
        heavy.start()
        assert wait_for(lambda: heavy.steps >= 1, timeout=60), heavy.errors
        time.sleep(0.2)  # its next Step holds the runner now
        with pytest.raises(grpc.RpcError) as late:
            s.Step(step_request(ids), timeout=0.3)
        assert late.value.code() == grpc.StatusCode.DEADLINE_EXCEEDED
        heavy.stop()
        heavy.join(timeout=60)
        # The late Step was not applied: the next one is every episode's first.
        results = s.Step(step_request(ids), timeout=60).results
        assert sorted({r.state.step for r in results}) == [1]
        assert server.alive(), server.describe()
    finally:
        server.stop()
