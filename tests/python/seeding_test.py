"""Gymnasium seeding: same seed -> same start and trajectory."""
import numpy as np

import aeropilot

GAINS = np.array([1.15, 0.012, 8.0, -0.3])


def run(env, steps=50, **reset_kwargs):
    obs, info = env.reset(**reset_kwargs)
    observations, rewards = [obs], []
    for _ in range(steps):
        obs, reward, *_ = env.step(GAINS)
        observations.append(obs)
        rewards.append(reward)
    return info["seed"], np.array(observations), np.array(rewards)


def test_same_seed_gives_bit_identical_episodes(target):
    with aeropilot.AirframeEnv(target) as a, aeropilot.AirframeEnv(target) as b:
        seed_a, obs_a, rew_a = run(a, seed=123)
        seed_b, obs_b, rew_b = run(b, seed=123)
        seed_c, obs_c, _ = run(a, seed=124)
    assert seed_a == seed_b == 123 and seed_c == 124
    assert np.array_equal(obs_a, obs_b) and np.array_equal(rew_a, rew_b)
    assert not np.array_equal(obs_a[0], obs_c[0])  # another seed, another start


def test_seeded_env_makes_later_unseeded_resets_repeatable(target):
    starts = []
    for _ in range(2):
        with aeropilot.AirframeEnv(target) as env:
            env.reset(seed=9)
            starts.append([tuple(env.reset()[0]) for _ in range(3)])
    assert starts[0] == starts[1]
    assert len(set(starts[0])) == 3


def test_unseeded_env_gets_fresh_seeds(target):
    with aeropilot.AirframeEnv(target) as env:
        seeds = {env.reset()[1]["seed"] for _ in range(4)}
    assert len(seeds) == 4


def test_seed_reproduces_across_transports(target):
    with aeropilot.AirframeEnv(target, transport="unary") as a, \
         aeropilot.AirframeEnv(target, transport="session") as b:
        _, obs_a, rew_a = run(a, seed=77)
        _, obs_b, rew_b = run(b, seed=77)
    assert np.array_equal(obs_a, obs_b) and np.array_equal(rew_a, rew_b)
