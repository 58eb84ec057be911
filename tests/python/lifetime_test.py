"""Closing an env frees its episodes on the server (Stats.live_episodes)."""
import time

import pytest

import aeropilot
from aeropilot.channel import env_stub, open_channel
from aeropilot.v1 import env_pb2


@pytest.fixture
def live_episodes(target):
    channel = open_channel(target)
    stub = env_stub(channel)
    yield lambda: stub.Stats(env_pb2.StatsRequest(), timeout=10).live_episodes
    channel.close()


def wait_for(predicate, timeout=5.0):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def test_vector_env_close_frees_its_session_episodes(target, live_episodes):
    before = live_episodes()
    venv = aeropilot.VectorAirframeEnv(target, 10)
    venv.reset(seed=0)
    assert live_episodes() == before + 10
    venv.reset(seed=1)  # re-initialises in place
    assert live_episodes() == before + 10
    venv.close()
    assert wait_for(lambda: live_episodes() == before), live_episodes()


@pytest.mark.parametrize("transport", ["unary", "session"])
def test_env_close_frees_its_episode(target, live_episodes, transport):
    before = live_episodes()
    env = aeropilot.AirframeEnv(target, transport=transport)
    for seed in range(3):
        env.reset(seed=seed)
    assert live_episodes() == before + 1
    env.close()
    assert wait_for(lambda: live_episodes() == before), live_episodes()
