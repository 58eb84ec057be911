"""VectorAirframeEnv in both wire forms of a batch against a real server: the
probe picks the columnar form (and leaves nothing behind), and the columnar
and per-episode forms give the same observations, rewards, flags and infos in
every auto-reset mode, with send/recv, and the same errors."""
import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import aeropilot
from aeropilot.channel import env_stub, open_channel
from aeropilot.v1 import env_pb2
from conftest import wait_for

GAINS = np.array([1.2, 0.01, 5.0, -0.25])
WILD = np.array([3.0, 0.05, 100.0, 2.0])  # diverges within a few dozen steps
START = {"alpha0_deg": 0.0, "mach0": 3.0, "h0_m": 10000.0}


def live_episodes(target):
    with open_channel(target) as channel:
        return env_stub(channel).Stats(env_pb2.StatsRequest(), timeout=10).live_episodes


def test_auto_picks_columns_and_the_probe_leaves_no_episode(target):
    before = live_episodes(target)
    with aeropilot.VectorAirframeEnv(target, 2) as venv:
        assert venv.batch_form == "columns"
        assert wait_for(lambda: live_episodes(target) == before), live_episodes(target)
        venv.reset(seed=0)
        assert live_episodes(target) == before + 2
    with pytest.raises(ValueError, match="batch_form"):
        aeropilot.VectorAirframeEnv(target, 2, batch_form="rows")


def run(target, form, mode, steps=40):
    """Every output of a staggered, partly diverging run: max_steps 3..6 per
    sub-env, sub-env 3 flying wild gains for a while, seeded auto-resets."""
    n = 4
    seen = []
    with aeropilot.VectorAirframeEnv(target, n, batch_form=form, autoreset_mode=mode,
                                     max_steps=5, **START) as venv:
        assert venv.batch_form == form
        seen.append(venv.reset(seed=3, options=[{"max_steps": k} for k in (3, 4, 5, 60)]))
        for k in range(steps):
            actions = np.array([GAINS, GAINS, GAINS, WILD if k < 30 else GAINS])
            seen.append(venv.step(actions))
    return seen


def assert_same(a, b, where=""):
    """Equal values, dtypes and shapes; the server's episode ids aside (they differ per run)."""
    if isinstance(a, dict):
        assert sorted(a) == sorted(b), where
        for key in a:
            if key != "episode_id":
                assert_same(a[key], b[key], f"{where}[{key!r}]")
    elif isinstance(a, tuple):
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{k}]")
    else:
        a, b = np.asarray(a), np.asarray(b)
        assert a.dtype == b.dtype and a.shape == b.shape, (where, a.dtype, b.dtype)
        np.testing.assert_array_equal(a, b, err_msg=where)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_both_forms_give_the_same_outputs(target, mode):
    columns, per_episode = run(target, "columns", mode), run(target, "per_episode", mode)
    ended = [np.logical_or(s[2], s[3]) for s in columns[1:]]
    assert sum(e.sum() for e in ended) >= 8  # auto-resets happened, a divergence too
    assert any(s[2][3] for s in columns[1:])
    for k, (a, b) in enumerate(zip(columns, per_episode)):
        assert_same(a, b, f"output {k}")


def test_both_forms_with_reset_mask_and_mixed_seeds(target):
    out = {}
    for form in ("columns", "per_episode"):
        with aeropilot.VectorAirframeEnv(target, 3, batch_form=form,
                                         autoreset_mode=AutoresetMode.DISABLED) as venv:
            first = venv.reset(seed=[1, None, 3])
            venv.step(np.tile(GAINS, (3, 1)))
            masked = venv.reset(seed=[None, 22, None],
                                options={"reset_mask": np.array([False, True, True])})
            out[form] = (first, masked, venv.step(np.tile(GAINS, (3, 1))))
    # Sub-env 1's first seed was the server's pick: only the seeded rows repeat.
    first_c, first_p = out["columns"][0], out["per_episode"][0]
    np.testing.assert_array_equal(first_c[0][[0, 2]], first_p[0][[0, 2]])
    assert first_c[1]["seed"][0] == 1 and first_c[1]["seed"][2] == 3
    masked_c, masked_p = out["columns"][1], out["per_episode"][1]
    assert masked_c[1]["seed"][1] == 22 and masked_c[1]["_seed"].tolist() == [False, True, True]
    # Sub-env 2 drew its seed from the generator seed 3 made, in both forms.
    assert masked_c[1]["seed"][2] == masked_p[1]["seed"][2] != 3
    np.testing.assert_array_equal(masked_c[0][1:], masked_p[0][1:])
    np.testing.assert_array_equal(out["columns"][2][0][1:], out["per_episode"][2][0][1:])


def test_both_forms_with_send_and_recv(target):
    out = {}
    for form in ("columns", "per_episode"):
        got = []
        with aeropilot.VectorAirframeEnv(target, 6, batch_size=2, batch_form=form,
                                         max_steps=3, **START) as pool:
            pool.async_reset(seed=9)
            for _ in range(20):
                result = pool.recv()
                got.append(result)
                pool.send(np.tile(GAINS, (2, 1)), result[4]["env_id"])
            for _ in range(3):
                pool.recv()
        out[form] = got
    for k, (a, b) in enumerate(zip(out["columns"], out["per_episode"])):
        assert_same(a, b, f"recv {k}")


def test_outputs_gymnasium_writes_are_writable(target):
    """ClipReward (a VectorizeTransformReward) writes rewards in place; the
    observations are the caller's own."""
    venv = gymnasium.wrappers.vector.ClipReward(
        aeropilot.VectorAirframeEnv(target, 3, max_steps=2, **START), min_reward=-0.5)
    try:
        obs, _ = venv.reset(seed=0)
        obs[:] = 0.0  # the env's own last observations are not the caller's array
        previous = obs
        for _ in range(3):
            obs, rewards, terminated, truncated, infos = venv.step(np.tile(WILD, (3, 1)))
            assert rewards.min() >= -0.5 and obs.flags.writeable
            assert not np.shares_memory(obs, previous) and np.all(obs[:, 2] > 5000.0)
            previous = obs
        assert venv.unwrapped.batch_form == "columns"
    finally:
        venv.close()


def test_a_bad_row_is_named_by_sub_env_in_both_forms(target):
    messages = {}
    for form in ("columns", "per_episode"):
        with aeropilot.VectorAirframeEnv(target, 3, batch_form=form) as venv:
            venv.reset(seed=0, options=[{"max_steps": 1}, {}, {}])
            venv.step(np.tile(GAINS, (3, 1)))  # sub-env 0 ends: reset on the next step
            actions = np.tile(GAINS, (3, 1))
            actions[2, 1] = np.nan
            with pytest.raises(aeropilot.InvalidArgumentError) as err:
                venv.step(actions)
            messages[form] = err.value.message
            venv.step(np.tile(GAINS, (3, 1)))  # still usable
    for form, message in messages.items():
        assert message.endswith("is sub-env 2)"), (form, message)
