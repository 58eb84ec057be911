"""The columnar wire form on its own (no server): requests packed as
little-endian row-major arrays, replies read back as arrays, broken replies
refused naming the field, the per-episode form giving the same Rows, and the
sub-envs' seed generators drawing what Gymnasium's per-env generators draw."""
import grpc
import numpy as np
import pytest

from aeropilot import batch, columns
from aeropilot.errors import EnvError
from aeropilot.results import STATE_KEYS
from aeropilot.sub_env_seeds import BLOCK, SEED_DRAW_HIGH, SubEnvSeeds
from aeropilot.v1 import env_pb2


def test_step_request_packs_ids_and_row_major_actions():
    ids = np.array([7, 2**63 + 5, 1], dtype=np.uint64)
    actions = np.arange(12, dtype=np.float32).reshape(3, 4).T.copy().T  # float32, Fortran order
    assert not actions.flags.c_contiguous
    request = columns.step_request(ids, actions)
    step = request.step.columns
    assert not request.step.steps and step.action_dim == 4 and step.with_state
    assert step.episode_ids == b"".join(int(i).to_bytes(8, "little") for i in ids)
    assert np.frombuffer(step.actions, "<f8").tolist() == list(range(12))
    # The bytes survive the wire (serialise, parse) unchanged.
    parsed = env_pb2.SessionRequest.FromString(request.SerializeToString())
    assert parsed.step.columns.actions == step.actions


def test_reset_request_shared_or_per_episode_options_and_seeds():
    shared = env_pb2.EpisodeOptions(mach0=3.0)
    request = columns.reset_request(np.array([0, 4], np.uint64), shared,
                                    seeds=np.array([10, 2**64 - 1], np.uint64))
    reset = request.reset.columns
    assert reset.options.mach0 == 3.0 and not reset.per_episode_options
    assert np.frombuffer(reset.seeds, "<u8").tolist() == [10, 2**64 - 1]
    assert np.frombuffer(reset.episode_ids, "<u8").tolist() == [0, 4]
    per = [env_pb2.EpisodeOptions(max_steps=k) for k in (3, 5)]
    reset = columns.reset_request(np.zeros(2, np.uint64), per_episode_options=per).reset.columns
    assert [o.max_steps for o in reset.per_episode_options] == [3, 5]
    assert not reset.HasField("options") and reset.seeds == b""


def test_columnar_reset_puts_mixed_seeds_into_per_episode_options():
    shared = env_pb2.EpisodeOptions(h0_m=9000.0)
    seeds = np.array([11, 0, 13], np.uint64)
    every = batch.ColumnarForm.reset(np.zeros(3, np.uint64), shared, seeds,
                                     np.ones(3, bool)).reset.columns
    assert np.frombuffer(every.seeds, "<u8").tolist() == [11, 0, 13]
    none = batch.ColumnarForm.reset(np.zeros(3, np.uint64), shared, seeds,
                                    np.zeros(3, bool)).reset.columns
    assert none.seeds == b"" and none.options.h0_m == 9000.0
    mixed = batch.ColumnarForm.reset(np.zeros(3, np.uint64), shared, seeds,
                                     np.array([True, False, True])).reset.columns
    assert mixed.seeds == b"" and len(mixed.per_episode_options) == 3
    assert [o.HasField("seed") for o in mixed.per_episode_options] == [True, False, True]
    assert [o.seed for o in mixed.per_episode_options] == [11, 0, 13]
    assert all(o.h0_m == 9000.0 for o in mixed.per_episode_options)
    assert not shared.HasField("seed")  # the shared message is not written


def result_columns(n=3, obs_dim=3, seed=0):
    """A synthetic columnar reply of n rows and the values it packs."""
    rng = np.random.default_rng(seed)
    values = {"episode_ids": np.arange(1, n + 1, dtype=np.uint64) * 10,
              "observations": rng.normal(size=(n, obs_dim)),
              "rewards": rng.normal(size=n),
              "terminated": np.arange(n) % 2 == 1, "truncated": np.arange(n) % 3 == 2,
              "states": rng.normal(size=(n, columns.STATE_DIM)),
              "seeds": np.arange(n, dtype=np.uint64) + 2**63}
    values["states"][:, -1] = np.arange(n)  # step
    reply = env_pb2.StepResponse()
    c = reply.columns
    c.rows, c.observation_dim, c.state_dim = n, obs_dim, columns.STATE_DIM
    c.episode_ids = values["episode_ids"].astype("<u8").tobytes()
    c.observations = values["observations"].astype("<f8").tobytes()
    c.rewards = values["rewards"].astype("<f8").tobytes()
    c.terminated = values["terminated"].astype(np.uint8).tobytes()
    c.truncated = values["truncated"].astype(np.uint8).tobytes()
    c.states = values["states"].astype("<f8").tobytes()
    c.seeds = values["seeds"].astype("<u8").tobytes()
    return reply, values


def test_unpack_reads_every_column_as_read_only_arrays():
    reply, want = result_columns(4)
    rows = columns.unpack(reply, want["episode_ids"], 3, "reset")
    for field in columns.Rows._fields:
        got = getattr(rows, field)
        np.testing.assert_array_equal(got, want[field], err_msg=field)
        assert got.dtype == want[field].dtype, field
        assert not got.flags.writeable, field
    step_rows = columns.unpack(reply, np.zeros(4, np.uint64), 3, "step")
    assert step_rows.seeds is None
    infos = batch.state_infos(rows)
    assert list(infos) == list(STATE_KEYS) + ["step", "episode_id"]
    np.testing.assert_array_equal(infos["alpha"], want["states"][:, 1])
    assert infos["step"].dtype == np.int64 and infos["step"].tolist() == [0, 1, 2, 3]


@pytest.mark.parametrize("field, damage, message", [
    ("rows", lambda c: setattr(c, "rows", 2), "columns.rows: 2, expected 3"),
    ("observation_dim", lambda c: setattr(c, "observation_dim", 6),
     "columns.observation_dim: 6, expected 3"),
    ("state_dim", lambda c: setattr(c, "state_dim", 0), "columns.state_dim: 0, expected 13"),
    ("observations", lambda c: setattr(c, "observations", c.observations[:-8]),
     "columns.observations: 64 bytes, expected 72 (3x3 float64)"),
    ("rewards", lambda c: setattr(c, "rewards", b""), "columns.rewards: 0 bytes, expected 24"),
    ("terminated", lambda c: setattr(c, "terminated", b"\x00\x02\x01"),
     "columns.terminated[1]: 2, expected 0 or 1"),
    ("seeds", lambda c: setattr(c, "seeds", b""), "columns.seeds: 0 bytes"),
    ("episode_ids", lambda c: setattr(c, "episode_ids", np.array([10, 30, 20], "<u8").tobytes()),
     "columns.episode_ids[1]: 30, expected 20"),
])
def test_a_broken_reply_is_refused_naming_the_field(field, damage, message):
    reply, want = result_columns(3)
    damage(reply.columns)
    with pytest.raises(EnvError) as err:
        columns.unpack(reply, want["episode_ids"], 3, "reset")
    assert err.value.code == grpc.StatusCode.INTERNAL
    assert message in err.value.message, err.value.message


def test_a_reply_without_columns_is_refused():
    with pytest.raises(EnvError, match="columns: missing"):
        columns.unpack(env_pb2.StepResponse(), np.zeros(1, np.uint64), 3, "step")


def test_per_episode_form_gives_the_same_rows():
    reply, want = result_columns(5, obs_dim=6)
    items = env_pb2.ResetResponse()
    for k in range(5):
        state = dict(zip(STATE_KEYS, want["states"][k, :-1].tolist()))
        items.episodes.add(episode_id=int(want["episode_ids"][k]),
                           observation=want["observations"][k].tolist(),
                           reward=want["rewards"][k], terminated=bool(want["terminated"][k]),
                           truncated=bool(want["truncated"][k]), seed=int(want["seeds"][k]),
                           state=env_pb2.State(step=k, **state))
    per_episode = batch.PerEpisodeForm.unpack("reset", items, want["episode_ids"], 6)
    columnar = batch.ColumnarForm.unpack("reset", reply, want["episode_ids"], 6)
    for field in columns.Rows._fields:
        a, b = getattr(per_episode, field), getattr(columnar, field)
        np.testing.assert_array_equal(a, b, err_msg=field)
        assert a.dtype == b.dtype, field


def test_per_episode_requests_carry_the_same_values():
    seeds, seeded = np.array([5, 0], np.uint64), np.array([True, False])
    reset = batch.PerEpisodeForm.reset(np.array([0, 9], np.uint64),
                                       env_pb2.EpisodeOptions(mach0=2.5), seeds, seeded)
    items = reset.reset.episodes
    assert [i.episode_id for i in items] == [0, 9] and [i.options.mach0 for i in items] == [2.5] * 2
    assert items[0].options.seed == 5 and not items[1].options.HasField("seed")
    step = batch.PerEpisodeForm.step(np.array([3, 4], np.uint64), np.array([[1., 2.], [3., 4.]]))
    assert [(s.episode_id, list(s.action)) for s in step.step.steps] == [(3, [1, 2]), (4, [3, 4])]


def test_merge_puts_each_part_at_its_positions():
    reply, want = result_columns(4)
    rows = columns.unpack(reply, want["episode_ids"], 3, "reset")
    first = rows._replace(**{f: getattr(rows, f)[:1] for f in columns.Rows._fields})
    rest = rows._replace(**{f: getattr(rows, f)[1:] for f in columns.Rows._fields})
    merged = batch.merge([(np.array([2]), first), (np.array([0, 1, 3]), rest)], 4)
    order = [1, 2, 0, 3]
    for field in columns.Rows._fields[:-1]:
        np.testing.assert_array_equal(getattr(merged, field), getattr(rows, field)[order])
    assert merged.seeds is None and merged.rewards.flags.writeable
    whole = batch.merge([(np.arange(4), rows)], 4)
    assert whole.observations is rows.observations  # one part in order: no copy


def test_masks_are_one_shared_read_only_array():
    infos = batch.with_masks({"a": np.zeros(3), "b": np.ones(3), "c": np.ones(3),
                              "_c": np.array([True, False, True])})
    assert infos["_a"] is infos["_b"] and infos["_a"].all() and not infos["_a"].flags.writeable
    assert infos["_c"].tolist() == [True, False, True]


def test_replace_rows_writes_new_arrays():
    view = np.frombuffer(np.arange(4.0).tobytes())
    out = batch.replace_rows({"x": view, "y": np.zeros(4)}, {"x": np.array([9.0, 8.0])},
                             np.array([1, 3]))
    assert out["x"].tolist() == [0.0, 9.0, 2.0, 8.0] and view.tolist() == [0, 1, 2, 3]
    assert out["y"] is not None


@pytest.mark.parametrize("message, env_ids, want", [
    ("steps[1].action: nan", [0, 2], "steps[1].action: nan (steps[1] is sub-env 2)"),
    ("columns.actions[1]: nan", [5, 7], "columns.actions[1]: nan (columns.actions[1] is sub-env 7)"),
    ("columns.actions[1]: nan", [0, 1], "columns.actions[1]: nan"),  # rows are sub-envs
    ("columns.action_dim: 3", [4, 5], "columns.action_dim: 3"),      # not a row
])
def test_name_sub_env(message, env_ids, want):
    error = EnvError(grpc.StatusCode.INVALID_ARGUMENT, message)
    assert batch.name_sub_env(error, np.array(env_ids)).message == want


def test_sub_env_seeds_draw_what_each_sub_envs_generator_draws():
    seeds = SubEnvSeeds(4)
    drawn, seeded = seeds.draw(np.arange(4))
    assert not seeded.any() and not drawn.any()  # never seeded: the server's pick
    seeds.seed(np.array([1, 3]), [100, 2**64 - 1])
    generators = {1: np.random.default_rng(100), 3: np.random.default_rng(2**64 - 1)}
    for k in range(BLOCK * 2 + 3):  # across block refills; sub-env 3 every other time
        env_ids = np.array([0, 1, 3]) if k % 2 else np.array([1, 0])
        drawn, seeded = seeds.draw(env_ids)
        assert seeded.tolist() == [i in generators for i in env_ids]
        for i, s, given in zip(env_ids, drawn.tolist(), seeded):
            if given:
                assert s == int(generators[i].integers(0, SEED_DRAW_HIGH)), (k, i)
    seeds.seed(np.array([1]), [100])  # reseeding starts the sequence again
    assert seeds.draw(np.array([1]))[0][0] == int(np.random.default_rng(100).integers(
        0, SEED_DRAW_HIGH))
