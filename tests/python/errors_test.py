"""Bad input raises an exception carrying the server's message; the server,
the env and other episodes go on serving."""
import grpc
import numpy as np
import pytest

import aeropilot

GAINS = np.array([1.2, 0.01, 5.0, -0.25])



def assert_still_serves(env):
    obs, info = env.reset(seed=0, options={"alpha0_deg": 0.0, "mach0": 3.0, "h0_m": 10000.0})
    obs, reward, terminated, truncated, info = env.step(GAINS)
    assert info["step"] == 1 and np.isfinite(reward)


def test_unknown_option_key_is_a_value_error_naming_it(target):
    with pytest.raises(ValueError, match="machnumber"):
        aeropilot.AirframeEnv(target, machnumber=3.0)
    with aeropilot.AirframeEnv(target) as env:
        with pytest.raises(ValueError, match="alpha0"):
            env.reset(options={"alpha0": 1.0})
        with pytest.raises(ValueError, match="reward"):
            env.reset(options={"reward": "sparse"})
        with pytest.raises(ValueError, match="action_mode"):
            env.reset(options={"action_mode": "thrust"})
        with pytest.raises(ValueError, match="substeps"):
            env.reset(options={"substeps": -1})
        assert_still_serves(env)


@pytest.mark.parametrize("options, field", [
    ({"substeps": 0}, "substeps"),
    ({"mach0": 9.0}, "mach0"),
    ({"alpha0_deg": float("nan")}, "alpha0_deg"),
    ({"aero_scale": [1.0] * 8}, "aero_scale"),
])
def test_option_out_of_range_is_invalid_argument(env, options, field):
    with pytest.raises(aeropilot.InvalidArgumentError) as err:
        env.reset(seed=0, options=options)
    assert err.value.code == grpc.StatusCode.INVALID_ARGUMENT
    assert field in err.value.message and field in str(err.value)
    assert isinstance(err.value, ValueError) and isinstance(err.value, RuntimeError)
    assert_still_serves(env)


@pytest.mark.parametrize("action, field", [
    ([1.2, 0.01, 5.0], "action"),
    ([1.2, 0.01, 5.0, -0.25, 0.0], "action"),
    ([1.2, float("nan"), 5.0, -0.25], "action"),
    ([1.2, 0.01, float("inf"), -0.25], "action"),
])
def test_bad_action_is_invalid_argument_and_episode_survives(env, action, field):
    env.reset(seed=3)
    env.step(GAINS)
    with pytest.raises(aeropilot.InvalidArgumentError) as err:
        env.step(action)
    assert field in err.value.message
    # The failed step did not advance the episode.
    obs, reward, terminated, truncated, info = env.step(GAINS)
    assert info["step"] == 2


def test_errors_do_not_touch_other_episodes(target):
    with aeropilot.AirframeEnv(target) as good, aeropilot.AirframeEnv(target) as bad, \
         aeropilot.AirframeEnv(target) as control:
        good.reset(seed=8)
        control.reset(seed=8)
        bad.reset(seed=8)
        for k in range(10):
            with pytest.raises(aeropilot.InvalidArgumentError):
                bad.step([np.nan] * 4)
            a = good.step(GAINS)
            b = control.step(GAINS)
            assert np.array_equal(a[0], b[0]) and a[1] == b[1]


def test_vector_env_surfaces_server_errors_and_goes_on(target):
    with aeropilot.VectorAirframeEnv(target, 3) as venv:
        with pytest.raises(aeropilot.InvalidArgumentError, match="substeps"):
            venv.reset(seed=0, options={"substeps": 0})
        venv.reset(seed=0)
        actions = np.tile(GAINS, (3, 1))
        actions[1, 2] = np.nan
        with pytest.raises(aeropilot.InvalidArgumentError, match="action"):
            venv.step(actions)
        obs, rewards, terminated, truncated, infos = venv.step(np.tile(GAINS, (3, 1)))
        assert infos["step"].tolist() == [1, 1, 1]


def test_unreachable_server_is_an_env_error():
    with pytest.raises(aeropilot.EnvError) as err:
        aeropilot.AirframeEnv("127.0.0.1:1", timeout=2.0)
    assert err.value.code in (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED)
    assert "127.0.0.1:1" in str(err.value)


def test_get_spec_of_unreachable_server_is_an_env_error():
    with pytest.raises(aeropilot.EnvError):
        aeropilot.get_spec("127.0.0.1:1", timeout=2.0)
