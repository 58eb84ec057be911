"""The client as Gymnasium's own tools see it, against a real server: check_env
on both registered ids with warnings turned into errors, gymnasium.make /
make_vec, the vector wrappers, the autoreset modes and the same trajectories as
N single envs."""
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.wrappers.vector import DictInfoToList, NormalizeObservation, RecordEpisodeStatistics

import aeropilot

GAINS = np.array([1.2, 0.01, 5.0, -0.25])


@pytest.mark.parametrize("env_id", sorted(aeropilot.ENV_IDS))
def test_check_env_passes_with_warnings_as_errors(target, env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gymnasium.make(env_id, target=target)
        try:
            assert isinstance(env.unwrapped, aeropilot.AirframeEnv)
            assert isinstance(env.observation_space, gymnasium.spaces.Box)
            assert isinstance(env.action_space, gymnasium.spaces.Box)
            check_env(env.unwrapped)
        finally:
            env.close()


def test_registered_ids_fix_mode_and_episode_length(target):
    spec = aeropilot.get_spec(target)
    for env_id, mode in (("aeropilot/Airframe-v0", "gains"), ("aeropilot/AirframeFin-v0", "fin")):
        registered = gymnasium.spec(env_id)
        assert registered.max_episode_steps == spec.episode_steps
        env = gymnasium.make(env_id, target=target)
        try:
            assert env.unwrapped.action_mode == mode
            assert env.action_space == gymnasium.spaces.Box(-1, 1, spec.action_space(mode).shape,
                                                            np.float32)
            env.reset(seed=0)
            truncated, steps = False, 0
            while not truncated:
                _, _, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape,
                                                                   np.float32))
                assert not terminated
                steps += 1
            assert steps == spec.episode_steps
        finally:
            env.close()


def test_make_vec_gives_the_vector_env(target):
    venv = gymnasium.make_vec("aeropilot/Airframe-v0", num_envs=3, target=target)
    try:
        assert isinstance(venv, aeropilot.VectorAirframeEnv)
        assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
        obs, _ = venv.reset(seed=0)
        assert obs.shape == (3, 3) and obs in venv.observation_space
    finally:
        venv.close()


def trajectory(venv, steps, actions):
    seen = []
    obs, infos = venv.reset(seed=7)
    seen.append(obs)
    for k in range(steps):
        obs, rewards, terminated, truncated, infos = venv.step(actions(k))
        seen.extend([obs, rewards, terminated, truncated])
        if "final_obs" in infos:
            # SyncVectorEnv's final_obs is an object array of rows.
            seen.append(np.stack(list(infos["final_obs"][infos["_final_obs"]])))
    return seen


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_same_trajectories_as_n_single_envs(target, mode):
    """Staggered ends (max_steps 3, 4, 5) and a diverging sub-env, so that the
    auto-resets (with seeds drawn from each sub-env's generator) are compared."""
    n, defaults = 3, {"alpha0_deg": 0.0, "mach0": 3.0, "h0_m": 10000.0}
    wild = np.array([3.0, 0.05, 100.0, 2.0])

    def actions(k):
        return np.array([GAINS, GAINS, wild if k % 12 < 6 else GAINS])

    ours = aeropilot.VectorAirframeEnv(target, n, autoreset_mode=mode, max_steps=7, **defaults)
    theirs = SyncVectorEnv([lambda: aeropilot.AirframeEnv(target, max_steps=7, **defaults)] * n,
                           autoreset_mode=mode)
    try:
        a, b = trajectory(ours, 30, actions), trajectory(theirs, 30, actions)
    finally:
        ours.close()
        theirs.close()
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_disabled_autoreset_and_reset_mask(target):
    with aeropilot.VectorAirframeEnv(target, 3, autoreset_mode=AutoresetMode.DISABLED,
                                     max_steps=2) as venv:
        first, _ = venv.reset(seed=[1, 2, 3], options=[{"max_steps": 1}, {}, {}])
        actions = np.tile(GAINS, (3, 1))
        obs, _, _, truncated, _ = venv.step(actions)
        assert truncated.tolist() == [True, False, False]
        with pytest.raises(aeropilot.EnvError) as err:  # ended, not reset: the server says so
            venv.step(actions)
        assert err.value.code.name == "FAILED_PRECONDITION"
        mask = np.array([True, False, False])
        reset_obs, infos = venv.reset(seed=[11, None, None], options={"reset_mask": mask})
        assert infos["_seed"].tolist() == [True, False, False] and infos["seed"][0] == 11
        np.testing.assert_array_equal(reset_obs[1:], obs[1:])  # the others keep their episode
        _, _, _, truncated, infos = venv.step(actions)
        assert truncated.tolist() == [False, True, True]
        assert infos["step"].tolist() == [1, 2, 2]
        with pytest.raises(ValueError, match="reset_mask"):
            venv.reset(options={"reset_mask": [True, False, False]})


def test_record_episode_statistics_and_dict_info_to_list(target):
    venv = RecordEpisodeStatistics(aeropilot.VectorAirframeEnv(target, 2, max_steps=4))
    listed = DictInfoToList(venv)
    try:
        listed.reset(seed=0, options=[{"max_steps": 3}, {}])
        returns = np.zeros(2)
        for k in range(4):
            _, rewards, terminated, truncated, infos = listed.step(np.tile(GAINS, (2, 1)))
            returns += rewards
            assert isinstance(infos, list) and len(infos) == 2
            assert set(infos[0]) >= {"alpha", "seed", "episode_id", "observation_clipped"}
            if k == 2:  # sub-env 0 ended at its 3rd step
                assert truncated.tolist() == [True, False]
                assert infos[0]["episode"]["l"] == 3 and "episode" not in infos[1]
                assert infos[0]["episode"]["r"] == pytest.approx(returns[0])
        assert truncated.tolist() == [False, True]
        assert infos[1]["episode"]["l"] == 4
    finally:
        listed.close()


def test_normalize_observation_wrapper(target):
    venv = NormalizeObservation(aeropilot.VectorAirframeEnv(target, 8))
    try:
        obs, _ = venv.reset(seed=0)
        for _ in range(20):
            obs, *_ = venv.step(np.tile(GAINS, (8, 1)))
        # Normalised: per-dimension mean near 0 and spread near 1 over the batch history.
        assert np.all(np.abs(obs.mean(axis=0)) < 3.0) and np.all(np.isfinite(obs))
        assert venv.obs_rms.count > 8 * 20
        assert np.all(np.abs(venv.obs_rms.mean[1:] - [3.0, 10000.0]) < [1.5, 5000.0])
    finally:
        venv.close()
