"""The spaces an env shows: Gymnasium Boxes from the server's GetSpec, the
normalised action map, and the rule that keeps observations finite."""
import gymnasium
import numpy as np
import pytest

import aeropilot
from aeropilot.actions import ActionMap
from aeropilot.observations import ObservationMap

PHYSICAL_GAINS = gymnasium.spaces.Box(np.array([-3.0, -0.05, -100.0, -2.0]),
                                      np.array([3.0, 0.05, 100.0, 2.0]), dtype=np.float64)


def test_normalised_actions_map_affinely_onto_the_physical_box():
    m = ActionMap(PHYSICAL_GAINS, normalized=True)
    assert m.space == gymnasium.spaces.Box(-1.0, 1.0, (4,), np.float32)
    np.testing.assert_allclose(m.to_server([-1, -1, -1, -1]), PHYSICAL_GAINS.low)
    np.testing.assert_allclose(m.to_server([1, 1, 1, 1]), PHYSICAL_GAINS.high)
    np.testing.assert_allclose(m.to_server([0, 0.5, -0.5, 2.0]), [0.0, 0.025, -50.0, 2.0])
    gains = np.array([1.2, 0.01, 5.0, -0.25])
    np.testing.assert_allclose(m.to_server(m.from_physical(gains)), gains, rtol=1e-6)
    batch = np.array([[0, 0, 0, 0], [1, 1, 1, 1]], dtype=np.float32)
    np.testing.assert_allclose(m.to_server(batch), [[0, 0, 0, 0], PHYSICAL_GAINS.high])


def test_physical_actions_pass_through():
    m = ActionMap(PHYSICAL_GAINS, normalized=False)
    assert m.space is PHYSICAL_GAINS
    np.testing.assert_array_equal(m.to_server([1.2, 0.01, 5, -0.25]), [1.2, 0.01, 5, -0.25])


def test_observation_rule_keeps_the_last_finite_value_and_clips():
    server = gymnasium.spaces.Box(np.array([-np.pi, 0.0, 0.0]), np.array([np.pi, 10.0, 50000.0]),
                                  dtype=np.float64)
    m = ObservationMap(server, ("alpha", "mach", "h"))
    assert m.space == server
    previous = np.array([0.1, 3.0, 10000.0])
    obs, changed = m.finite([0.2, 3.1, 10001.0], previous)
    np.testing.assert_array_equal(obs, [0.2, 3.1, 10001.0])
    assert not changed
    obs, changed = m.finite([np.nan, np.inf, -7.0], previous)
    np.testing.assert_array_equal(obs, [0.1, 3.0, 0.0])  # NaN, inf -> previous; h clipped at 0
    assert changed and obs in m.space
    obs, changed = m.finite([np.nan, 1e9, 5.0])  # at reset: the box's centre
    np.testing.assert_array_equal(obs, [0.0, 10.0, 5.0])
    batch, changed = m.finite([[np.nan, 3.0, 1.0], [0.0, 3.0, 1.0]], np.zeros((2, 3)))
    np.testing.assert_array_equal(changed, [True, False])
    np.testing.assert_array_equal(batch[0], [0.0, 3.0, 1.0])


def test_an_infinite_server_bound_is_refused_naming_the_dimension():
    server = gymnasium.spaces.Box(np.array([-1.0, -np.inf]), np.array([1.0, np.inf]), dtype=np.float64)
    with pytest.raises(ValueError, match="'new_dim'"):
        ObservationMap(server, ("alpha", "new_dim"))


def test_the_server_publishes_a_finite_observation_box(target):
    with aeropilot.AirframeEnv(target) as env:
        assert np.all(np.isfinite(env.observation_space.low))
        np.testing.assert_allclose(env.observation_space.high, [np.pi, 10.0, 50000.0])


def test_gains_spaces_come_from_the_server(target):
    with aeropilot.AirframeEnv(target) as env:
        assert isinstance(env.observation_space, gymnasium.spaces.Box)
        assert env.observation_space.shape == (3,)
        assert env.action_space.shape == (4,)
        # SPEC: |K| <= (3, 0.05, 100, 2).
        np.testing.assert_allclose(env.action_space.high, [3.0, 0.05, 100.0, 2.0])
        np.testing.assert_allclose(env.action_space.low, [-3.0, -0.05, -100.0, -2.0])
        assert env.action_space.contains(np.array([1.2, 0.01, 5.0, -0.25]))
        assert env.action_space.contains(env.action_space.sample())
        assert env.server_spec.observation_names()[0] == ("alpha", "mach", "h")


def test_fin_spaces_come_from_the_server(target):
    with aeropilot.AirframeEnv(target, action_mode="fin") as env:
        assert env.observation_space.shape == (6,)
        assert env.action_space.shape == (1,)
        np.testing.assert_allclose(env.action_space.high, [np.radians(30.0)])


def test_normalised_env_steps_the_physical_action(target):
    """-1..1 actions reach the server as the physical action they map onto."""
    gains = [1.2, 0.01, 5.0, -0.25]
    with aeropilot.AirframeEnv(target) as physical, \
            aeropilot.AirframeEnv(target, normalize_actions=True) as normalised:
        physical.reset(seed=4)
        normalised.reset(seed=4)
        unit = normalised.to_action(gains)
        assert unit in normalised.action_space
        for _ in range(20):
            a = physical.step(gains)
            b = normalised.step(unit)
        np.testing.assert_allclose(b[0], a[0], rtol=1e-6)
        assert b[1] == pytest.approx(a[1], rel=1e-5)


def test_action_mode_is_fixed_at_construction(target):
    with aeropilot.AirframeEnv(target) as env:
        with pytest.raises(ValueError, match="action_mode is fixed"):
            env.reset(options={"action_mode": "fin"})
        assert env.action_space.shape == (4,)
        env.reset(options={"action_mode": "gains"})


def test_get_spec(target):
    spec = aeropilot.get_spec(target)
    assert spec.dt == pytest.approx(0.01)
    assert spec.episode_steps == 200
    for key in ("alpha0_deg", "mach0", "h0_m", "command_mps2", "substeps", "aero_scale",
                "alpha_limit_deg", "reward_floor", "diverged_step_reward"):
        assert key in spec.options, key
    assert spec.options["substeps"]["default"] == 5
    assert spec.limits["max_episodes_per_session"] >= 1
