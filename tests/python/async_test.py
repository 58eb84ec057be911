"""Asynchronous stepping: step_async/step_wait, and EnvPool's async_reset /
send(actions, env_ids) / recv() with batch_size < num_envs."""
import numpy as np
import pytest

import aeropilot

GAINS = np.array([1.2, 0.01, 5.0, -0.25])


def test_step_async_then_step_wait_is_step(target):
    with aeropilot.VectorAirframeEnv(target, 3) as a, aeropilot.VectorAirframeEnv(target, 3) as b:
        a.reset(seed=5)
        b.reset(seed=5)
        for _ in range(10):
            a.step_async(np.tile(GAINS, (3, 1)))
            with pytest.raises(RuntimeError, match="pending"):
                a.step(np.tile(GAINS, (3, 1)))
            got = a.step_wait()
            want = b.step(np.tile(GAINS, (3, 1)))
            for x, y in zip(got[:4], want[:4]):
                np.testing.assert_array_equal(x, y)
        with pytest.raises(RuntimeError, match="step_wait"):
            a.step_wait()


def test_send_recv_batches_give_each_sub_env_its_own_trajectory(target):
    """4 sub-envs in batches of 2, auto-resetting (max_steps 5): every sub-env
    sees what it sees in a synchronous env with the same seeds."""
    n, steps = 4, 12
    with aeropilot.VectorAirframeEnv(target, n, batch_size=2, max_steps=5) as pool, \
            aeropilot.VectorAirframeEnv(target, n, max_steps=5) as sync:
        obs, _ = sync.reset(seed=20)
        want = [[obs[i]] for i in range(n)]
        for _ in range(steps):
            obs, rewards, _, truncated, _ = sync.step(np.tile(GAINS, (n, 1)))
            for i in range(n):
                want[i].append((obs[i], rewards[i], truncated[i]))

        pool.async_reset(seed=20)
        got = [[] for _ in range(n)]
        for _ in range(n // 2):
            obs, _, _, _, infos = pool.recv()
            assert len(infos["env_id"]) == 2
            for row, i in enumerate(infos["env_id"]):
                got[i].append(obs[row])
            pool.send(np.tile(GAINS, (2, 1)), infos["env_id"])
        while min(len(g) for g in got) <= steps:
            obs, rewards, _, truncated, infos = pool.recv()
            for row, i in enumerate(infos["env_id"]):
                got[i].append((obs[row], rewards[row], truncated[row]))
            pool.send(np.tile(GAINS, (2, 1)), infos["env_id"])
        while True:  # drain what is in flight
            try:
                pool.recv()
            except RuntimeError:
                break
    for i in range(n):
        np.testing.assert_array_equal(got[i][0], want[i][0])
        for (o, r, t), (wo, wr, wt) in zip(got[i][1:steps + 1], want[i][1:]):
            np.testing.assert_array_equal(o, wo)
            assert r == wr and t == wt


def test_send_refuses_a_sub_env_in_flight_and_bad_ids(target):
    with aeropilot.VectorAirframeEnv(target, 4, batch_size=2) as pool:
        with pytest.raises(RuntimeError, match="reset"):
            pool.send(np.tile(GAINS, (2, 1)), [0, 1])
        pool.async_reset(seed=0)
        with pytest.raises(ValueError, match=r"env_ids\[0\]: sub-env 0 has a batch in flight"):
            pool.send(np.tile(GAINS, (2, 1)), [0, 1])
        obs, _, _, _, infos = pool.recv()
        assert infos["env_id"].tolist() == [0, 1]
        with pytest.raises(ValueError, match="env_ids"):
            pool.send(np.tile(GAINS, (2, 1)), [0, 0])
        with pytest.raises(ValueError, match="env_ids"):
            pool.send(np.tile(GAINS, (2, 1)), [0, 9])
        with pytest.raises(ValueError, match="actions"):
            pool.send(np.tile(GAINS, (3, 1)), [0, 1])
        pool.send(np.tile(GAINS, (2, 1)), [0, 1])
        assert pool.recv()[4]["env_id"].tolist() == [2, 3]
        obs, rewards, *_ , infos = pool.recv()
        assert infos["env_id"].tolist() == [0, 1] and infos["step"].tolist() == [1, 1]
        with pytest.raises(RuntimeError, match="nothing sent"):
            pool.recv()


def test_batch_size_must_fit(target):
    with pytest.raises(ValueError, match="batch_size"):
        aeropilot.VectorAirframeEnv(target, 4, batch_size=5)
