"""Box space semantics (no server needed) and the spaces the server describes."""
import numpy as np
import pytest

import aeropilot
from aeropilot import Box


def test_box_contains_sample_and_bounds():
    box = Box(low=[-1.0, 0.0], high=[1.0, 10.0], seed=3)
    assert box.shape == (2,)
    assert box.dtype == np.float64
    for _ in range(100):
        assert box.contains(box.sample())
    assert not box.contains(np.array([1.5, 5.0]))
    assert not box.contains(np.array([0.0, 5.0, 1.0]))
    assert not box.contains(np.array([np.nan, 5.0]))
    assert [0.5, 5] in box


def test_box_sample_is_seeded_and_handles_infinite_bounds():
    a = Box(low=[-np.inf, 0.0, -np.inf], high=[np.inf, np.inf, 2.0], seed=7)
    b = Box(low=[-np.inf, 0.0, -np.inf], high=[np.inf, np.inf, 2.0], seed=7)
    xs = np.array([a.sample() for _ in range(200)])
    assert np.array_equal(xs, np.array([b.sample() for _ in range(200)]))
    assert np.all(np.isfinite(xs))
    assert np.all(xs[:, 1] >= 0.0) and np.all(xs[:, 2] <= 2.0)
    assert not a.is_bounded()


def test_box_rejects_low_above_high():
    with pytest.raises(ValueError):
        Box(low=[1.0], high=[0.0])


def test_gains_spaces_come_from_the_server(target):
    with aeropilot.AirframeEnv(target) as env:
        assert env.observation_space.shape == (3,)
        assert env.action_space.shape == (4,)
        # SPEC: |K| <= (3, 0.05, 100, 2).
        np.testing.assert_allclose(env.action_space.high, [3.0, 0.05, 100.0, 2.0])
        np.testing.assert_allclose(env.action_space.low, [-3.0, -0.05, -100.0, -2.0])
        assert env.action_space.contains(np.array([1.2, 0.01, 5.0, -0.25]))
        assert env.action_space.contains(env.action_space.sample())


def test_fin_spaces_come_from_the_server(target):
    with aeropilot.AirframeEnv(target, action_mode="fin") as env:
        assert env.observation_space.shape == (6,)
        assert env.action_space.shape == (1,)
        np.testing.assert_allclose(env.action_space.high, [np.radians(30.0)])


def test_get_spec(target):
    spec = aeropilot.get_spec(target)
    assert spec.dt == pytest.approx(0.01)
    assert spec.episode_steps == 200
    for key in ("alpha0_deg", "mach0", "h0_m", "command_mps2", "substeps", "aero_scale"):
        assert key in spec.options, key
    assert spec.options["substeps"]["default"] == 5
    assert spec.limits["max_episodes_per_session"] >= 1
