"""AirframeEnv reset/step/close semantics (both transports)."""
import numpy as np
import pytest

import aeropilot

GAINS = np.array([1.2, 0.01, 5.0, -0.25])
STATE_KEYS = ("t", "alpha", "q", "theta", "mach", "h", "delta", "delta_dot", "az", "az_ref")



def test_reset_returns_the_requested_start(env):
    obs, info = env.reset(seed=1, options={"alpha0_deg": 5.0, "mach0": 3.2, "h0_m": 9000.0})
    assert obs.dtype == np.float64 and obs.shape == (3,)
    np.testing.assert_allclose(obs, [np.radians(5.0), 3.2, 9000.0])
    for key in STATE_KEYS + ("x_i", "seed", "step"):
        assert key in info, key
    assert info["t"] == 0.0 and info["step"] == 0 and info["seed"] == 1
    assert info["q"] == 0.0 and info["theta"] == pytest.approx(np.radians(5.0))  # level flight
    assert info["delta"] == 0.0 and info["delta_dot"] == 0.0 and info["x_i"] == 0.0
    assert info["options"]["alpha0_deg"] == 5.0
    assert info["options"]["substeps"] == 5 and info["options"]["reward"] == "shaped"


def test_episode_runs_200_steps_then_truncates(env):
    env.reset(seed=2, options={"alpha0_deg": 0.0, "mach0": 3.0, "h0_m": 10000.0})
    for k in range(1, 201):
        obs, reward, terminated, truncated, info = env.step(GAINS)
        assert info["step"] == k and info["t"] == pytest.approx(0.01 * k)
        assert not terminated
        assert truncated == (k == 200)
        assert reward <= 0.0
    # Tracking the 100 m/s^2 step with the nominal gains.
    assert info["az"] == pytest.approx(100.0, abs=10.0)
    with pytest.raises(aeropilot.EnvError) as err:
        env.step(GAINS)
    assert err.value.code.name == "FAILED_PRECONDITION"
    obs, info = env.reset(seed=2)  # the same env goes on
    assert info["step"] == 0


def test_max_steps_option_truncates_early(env):
    env.reset(seed=3, options={"max_steps": 10})
    truncated = [env.step(GAINS)[3] for _ in range(10)]
    assert truncated == [False] * 9 + [True]


def test_step_before_reset_and_after_close(target):
    env = aeropilot.AirframeEnv(target)
    with pytest.raises(RuntimeError):
        env.step(GAINS)
    env.reset(seed=0)
    env.close()
    env.close()  # idempotent
    with pytest.raises(RuntimeError):
        env.step(GAINS)


def test_options_override_constructor_defaults(target):
    with aeropilot.AirframeEnv(target, mach0=2.5, h0_m=7000.0) as env:
        obs, _ = env.reset(seed=4)
        assert obs[1] == 2.5 and obs[2] == 7000.0
        obs, _ = env.reset(seed=4, options={"mach0": 3.5})
        assert obs[1] == 3.5 and obs[2] == 7000.0


def test_unset_initial_conditions_are_drawn_from_the_envelope(env):
    for seed in range(20):
        obs, info = env.reset(seed=seed)
        assert -np.radians(20.0) <= obs[0] <= np.radians(20.0)
        assert 2.0 <= obs[1] <= 4.0
        assert 6000.0 <= obs[2] <= 14000.0


def test_reset_reuses_one_episode(env):
    env.reset(seed=5)
    first = env.episode_id
    env.step(GAINS)
    env.reset(seed=6)
    assert env.episode_id == first


def test_fin_mode_observes_six_values(target):
    with aeropilot.AirframeEnv(target, action_mode="fin") as env:
        obs, info = env.reset(seed=1, options={"alpha0_deg": 0.0, "mach0": 3.0, "h0_m": 10000.0})
        assert obs.shape == (6,)
        np.testing.assert_allclose(obs, [info["alpha"], info["q"], info["mach"], info["h"],
                                         info["az"], info["az_ref"]])
        obs, reward, terminated, truncated, info = env.step([np.radians(-2.0)])
        assert obs.shape == (6,)
        np.testing.assert_allclose(obs, [info["alpha"], info["q"], info["mach"], info["h"],
                                         info["az"], info["az_ref"]])


def test_diverging_gains_terminate_the_episode(env):
    env.reset(seed=0, options={"alpha0_deg": 0.0, "mach0": 3.0, "h0_m": 10000.0})
    wild = [3.0, 0.05, 100.0, 2.0]  # K_g > 0: the wrong sign, unstable
    for k in range(1, 201):
        obs, reward, terminated, truncated, info = env.step(wild)
        if terminated:
            break
    assert terminated and not truncated and k < 50
    # The observation rule (aeropilot.observations): finite and inside the
    # space, the raw (non-finite) state in info.
    assert np.all(np.isfinite(obs)) and obs in env.observation_space
    assert info["observation_clipped"]
    raw = np.array([info["alpha"], info["mach"], info["h"]])
    assert not np.all(np.isfinite(raw))
    assert np.isfinite(reward)
    # SPEC/episode.h: the diverged episode is charged -10 per remaining step.
    assert reward == pytest.approx(-10.0 * (200 - k + 1), rel=0.01)
    with pytest.raises(aeropilot.EnvError) as err:
        env.step(GAINS)
    assert err.value.code.name == "FAILED_PRECONDITION"
    obs, info = env.reset(seed=0)
    assert np.all(np.isfinite(obs))


def test_divergence_options_are_the_servers_rule(env):
    """alpha_limit_deg, reward_floor and diverged_step_reward pass through;
    the server decides terminated and the reward."""
    options = {"alpha0_deg": 0.0, "mach0": 3.0, "h0_m": 10000.0,
               "alpha_limit_deg": 30.0, "reward_floor": -4.0, "diverged_step_reward": -4.0}
    _, info = env.reset(seed=0, options=options)
    for key, value in options.items():
        assert info["options"][key] == value
    wild = [3.0, 0.05, 100.0, 2.0]
    rewards = []
    for k in range(1, 201):
        obs, reward, terminated, truncated, info = env.step(wild)
        rewards.append(reward)
        if terminated:
            break
    assert terminated and not truncated
    assert abs(info["alpha"]) > np.radians(30.0) and np.isfinite(info["alpha"])
    assert obs in env.observation_space
    assert all(r >= -4.0 for r in rewards[:-1])
    # The last step: its own (floored) reward plus -4 for each step not flown.
    assert -4.0 * (200 - k + 1) <= rewards[-1] <= -4.0 * (200 - k) + 1e-9
    with pytest.raises(aeropilot.InvalidArgumentError, match="alpha_limit_deg"):
        env.reset(options={"alpha_limit_deg": -1.0})
