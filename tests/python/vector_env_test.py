"""VectorAirframeEnv: shapes, per-sub-env seeds and next-step auto-reset."""
import numpy as np
import pytest

import aeropilot

GAINS = np.array([1.2, 0.01, 5.0, -0.25])


def test_shapes_and_spaces(target):
    with aeropilot.VectorAirframeEnv(target, 5) as venv:
        assert venv.single_observation_space.shape == (3,)
        assert venv.single_action_space.shape == (4,)
        assert venv.observation_space.shape == (5, 3)
        assert venv.action_space.shape == (5, 4)
        obs, infos = venv.reset(seed=10)
        assert obs.shape == (5, 3) and obs.dtype == np.float64
        for key in ("t", "alpha", "q", "theta", "mach", "h", "delta", "delta_dot", "az",
                    "az_ref", "seed", "episode_id", "autoreset"):
            assert infos[key].shape == (5,), key
        assert list(infos["seed"]) == [10, 11, 12, 13, 14]
        assert len(set(infos["episode_id"].tolist())) == 5
        obs, rewards, terminated, truncated, infos = venv.step(np.tile(GAINS, (5, 1)))
        assert obs.shape == (5, 3)
        assert rewards.shape == terminated.shape == truncated.shape == (5,)
        assert terminated.dtype == bool and truncated.dtype == bool
        np.testing.assert_allclose(infos["t"], 0.01)


def test_sub_env_matches_single_env_with_its_seed(target):
    with aeropilot.VectorAirframeEnv(target, 3) as venv, aeropilot.AirframeEnv(target) as env:
        vobs, _ = venv.reset(seed=40)
        obs, _ = env.reset(seed=42)
        assert np.array_equal(vobs[2], obs)
        for _ in range(20):
            vobs, vrew, *_ = venv.step(np.tile(GAINS, (3, 1)))
            obs, rew, *_ = env.step(GAINS)
        assert np.array_equal(vobs[2], obs) and vrew[2] == rew


def test_next_step_auto_reset(target):
    with aeropilot.VectorAirframeEnv(target, 2, max_steps=3) as venv:
        venv.reset(seed=[1, 2], options={"max_steps": 5})
        actions = np.tile(GAINS, (2, 1))
        flags = [venv.step(actions)[3].tolist() for _ in range(5)]
        assert flags == [[False, False]] * 4 + [[True, True]]
        # The next step resets both, ignoring the (otherwise invalid) actions.
        obs, rewards, terminated, truncated, infos = venv.step(np.full((2, 4), np.nan))
        assert infos["autoreset"].tolist() == [True, True]
        assert rewards.tolist() == [0.0, 0.0]
        assert not terminated.any() and not truncated.any()
        assert infos["step"].tolist() == [0, 0] and infos["t"].tolist() == [0.0, 0.0]
        np.testing.assert_array_equal(obs[:, 0], infos["alpha"])
        # Auto-reset takes the constructor's defaults: episodes of 3 steps now.
        flags = [venv.step(actions)[3].tolist() for _ in range(3)]
        assert flags == [[False, False], [False, False], [True, True]]


def run_staggered(target):
    """Sub-env 0 ends after 2 steps, sub-env 1 after 4; 6 steps; what was seen."""
    with aeropilot.VectorAirframeEnv(target, 2, max_steps=3) as venv:
        _, infos = venv.reset(seed=100, options=[{"max_steps": 2}, {"max_steps": 4}])
        ids = infos["episode_id"].copy()
        actions = np.tile(GAINS, (2, 1))
        seen = []
        for _ in range(6):
            obs, rewards, terminated, truncated, infos = venv.step(actions)
            seen.append({"obs": obs, "rewards": rewards, "truncated": truncated,
                         "autoreset": infos["autoreset"], "seed": infos["seed"],
                         "step": infos["step"]})
        assert np.array_equal(infos["episode_id"], ids)  # re-initialised in place
        return seen


def test_auto_reset_with_staggered_ends_and_repeatable_seeds(target):
    first, second = run_staggered(target), run_staggered(target)
    autoreset = np.array([s["autoreset"] for s in first])
    truncated = np.array([s["truncated"] for s in first])
    steps = np.array([s["step"] for s in first])
    assert truncated.tolist() == [[False, False], [True, False], [False, False],
                                  [False, True], [False, False], [True, False]]
    assert autoreset.tolist() == [[False, False], [False, False], [True, False],
                                  [False, False], [False, True], [False, False]]
    assert steps.tolist() == [[1, 1], [2, 2], [0, 3], [1, 4], [2, 0], [3, 1]]
    assert first[2]["rewards"][0] == 0.0 and first[2]["rewards"][1] < 0.0
    for a, b in zip(first, second):
        for key in a:
            assert np.array_equal(a[key], b[key]), key
    # Auto-reset seeds come from each sub-env's seeded generator: new, not seed + i.
    assert first[0]["seed"].tolist() == [100, 101]
    assert first[5]["seed"][0] not in (100, 101) and first[5]["seed"][1] not in (100, 101)
    assert first[5]["seed"][0] != first[5]["seed"][1]


def test_fin_mode_vector(target):
    with aeropilot.VectorAirframeEnv(target, 4, action_mode="fin") as venv:
        obs, _ = venv.reset(seed=0)
        assert obs.shape == (4, 6)
        obs, *_ = venv.step(np.zeros((4, 1)))
        assert obs.shape == (4, 6)


def test_bad_actions_shape_is_rejected(target):
    with aeropilot.VectorAirframeEnv(target, 3) as venv:
        venv.reset(seed=0)
        with pytest.raises(ValueError, match="actions"):
            venv.step(np.zeros((3, 3)))
        venv.step(np.tile(GAINS, (3, 1)))  # still usable


def test_num_envs_must_be_positive(target):
    with pytest.raises(ValueError, match="num_envs"):
        aeropilot.VectorAirframeEnv(target, 0)


def test_terminated_sub_env_auto_resets_alone(target):
    with aeropilot.VectorAirframeEnv(target, 2, alpha0_deg=0.0, mach0=3.0, h0_m=10000.0) as venv:
        venv.reset(seed=0)
        actions = np.array([GAINS, [3.0, 0.05, 100.0, 2.0]])  # sub-env 1 diverges
        for k in range(1, 50):
            obs, rewards, terminated, truncated, infos = venv.step(actions)
            if terminated[1]:
                break
        assert terminated.tolist() == [False, True] and not truncated.any()
        obs, rewards, terminated, truncated, infos = venv.step(np.tile(GAINS, (2, 1)))
        assert infos["autoreset"].tolist() == [False, True]
        assert infos["step"].tolist() == [k + 1, 0]
        assert rewards[1] == 0.0 and np.all(np.isfinite(obs))


def test_error_names_the_sub_env_when_some_were_auto_reset(target):
    with aeropilot.VectorAirframeEnv(target, 3) as venv:
        venv.reset(seed=0, options=[{"max_steps": 1}, {}, {}])
        venv.step(np.tile(GAINS, (3, 1)))  # sub-env 0 ends: reset on the next step
        actions = np.tile(GAINS, (3, 1))
        actions[2, 0] = np.nan
        with pytest.raises(aeropilot.InvalidArgumentError) as err:
            venv.step(actions)
        # Row 1 of the step request (sub-env 0 was reset in another one).
        assert err.value.message.startswith("columns.actions[1][0]: nan")
        assert err.value.message.endswith("(columns.actions[1] is sub-env 2)")
