"""Closing an env frees its episodes on the server (Stats.live_episodes)."""
import time

import pytest

import aeropilot
from aeropilot.channel import env_stub, open_channel
from aeropilot.v1 import env_pb2
from conftest import wait_for


@pytest.fixture
def live_episodes(target):
    channel = open_channel(target)
    stub = env_stub(channel)
    yield lambda: stub.Stats(env_pb2.StatsRequest(), timeout=10).live_episodes
    channel.close()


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


def test_env_outlives_the_idle_expiry_of_its_episode():
    """A unary episode left idle past --idle-expiry-s is freed by the server:
    step() then raises NOT_FOUND, and reset() quietly starts a new episode."""
    from conftest import SERVER, ServerProcess
    if not SERVER.exists():
        pytest.skip(f"{SERVER} not built (set AEROPILOT_BIN_DIR to the directory holding it)")
    proc = ServerProcess(["--idle-expiry-s", "0.2"])
    try:
        with aeropilot.AirframeEnv(proc.target) as env:
            env.reset(seed=4)
            first = env.episode_id
            env.step([1.2, 0.01, 5.0, -0.25])
            time.sleep(1.5)
            with pytest.raises(aeropilot.EnvError) as err:
                env.step([1.2, 0.01, 5.0, -0.25])
            assert err.value.code.name == "NOT_FOUND"
            obs, info = env.reset(seed=4)
            assert env.episode_id != first and info["step"] == 0
            assert env.step([1.2, 0.01, 5.0, -0.25])[4]["step"] == 1
    finally:
        assert proc.stop() == 0, "".join(proc.output)


def test_a_killed_client_leaves_no_stream_episodes_behind(target, live_episodes):
    import signal
    import subprocess
    import sys

    before = live_episodes()
    script = ("import sys, aeropilot\n"
              f"v = aeropilot.VectorAirframeEnv({target!r}, 8)\n"
              "v.reset(seed=0)\n"
              "print('ready', flush=True)\n"
              "sys.stdin.read()\n")
    child = subprocess.Popen([sys.executable, "-c", script], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "ready"
        assert live_episodes() == before + 8
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    assert wait_for(lambda: live_episodes() == before), live_episodes()
