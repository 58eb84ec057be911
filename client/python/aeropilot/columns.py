"""The columnar form of a batch (env.proto's ResetColumns, StepColumns and
ResultColumns): requests packed from numpy arrays with ``ndarray.tobytes()``,
replies read with ``numpy.frombuffer``, so that no Python code runs per
episode. Arrays are little-endian; row i of every array is the episode of
row i of the request; matrices are row-major.

The arrays read from a reply are read-only views of its bytes (no copy).
A reply whose arrays do not have the sizes its ``rows`` and dimensions say
raises EnvError(INTERNAL) naming the field: a broken server, not bad input.
"""
import collections

import grpc
import numpy as np

from aeropilot.errors import EnvError
from aeropilot.v1 import env_pb2

U64 = np.dtype("<u8")
F64 = np.dtype("<f8")
# ResultColumns.states: State's fields 1..13 in field order (step as a double).
STATE_DIM = len(env_pb2.State.DESCRIPTOR.fields)

# One batch's outcome as arrays, in request order, whichever form carried it:
# episode_ids uint64 (n,), observations float64 (n, d) as the server sent them,
# rewards float64 (n,), terminated and truncated bool (n,), states float64
# (n, 13), seeds uint64 (n,) (a reset's) or None (a step's).
Rows = collections.namedtuple(
    "Rows", ("episode_ids", "observations", "rewards", "terminated", "truncated", "states",
             "seeds"))


def reset_request(episode_ids, options=None, per_episode_options=None, seeds=None):
    """A SessionRequest resetting ``episode_ids`` (uint64, 0: create) with one
    EpisodeOptions for every row, or ``per_episode_options`` (one each), and
    ``seeds`` (uint64, one per row, overriding the options' seed) or None."""
    request = env_pb2.SessionRequest()
    columns = request.reset.columns
    columns.episode_ids = np.ascontiguousarray(episode_ids, U64).tobytes()
    if per_episode_options is not None:
        columns.per_episode_options.extend(per_episode_options)
    elif options is not None:
        columns.options.CopyFrom(options)
    if seeds is not None:
        columns.seeds = np.ascontiguousarray(seeds, U64).tobytes()
    columns.with_state = True
    return request


def step_request(episode_ids, actions):
    """A SessionRequest stepping ``episode_ids`` (uint64) with the rows of
    ``actions`` (float64, shape (n, action_dim))."""
    actions = np.ascontiguousarray(actions, F64)
    request = env_pb2.SessionRequest()
    columns = request.step.columns
    columns.episode_ids = np.ascontiguousarray(episode_ids, U64).tobytes()
    columns.action_dim = actions.shape[1]
    columns.actions = actions.tobytes()
    columns.with_state = True
    return request


def has_columns(reply):
    """Whether a ResetResponse or StepResponse came in the columnar form."""
    return reply.HasField("columns")


def unpack(reply, sent_ids, observation_dim, kind):
    """Rows of a columnar ResetResponse or StepResponse (``kind`` "reset" or
    "step") answering a request for ``sent_ids``; ``seeds`` is None for a step."""
    if not has_columns(reply):
        raise _broken("columns", "missing (the request was columnar)")
    columns = reply.columns
    n = len(sent_ids)
    if columns.rows != n:
        raise _broken("columns.rows", f"{columns.rows}, expected {n} (the request's rows)")
    if columns.observation_dim != observation_dim:
        raise _broken("columns.observation_dim",
                      f"{columns.observation_dim}, expected {observation_dim}")
    if columns.state_dim != STATE_DIM:
        raise _broken("columns.state_dim", f"{columns.state_dim}, expected {STATE_DIM} "
                      "(the request asked for states)")
    raw_ids = columns.episode_ids
    episode_ids = _array(raw_ids, U64, (n,), "episode_ids")
    if raw_ids != sent_ids.tobytes():  # equal for every step: one memcmp
        given = sent_ids != 0          # a reset's 0 rows created new episodes
        wrong = np.flatnonzero(given & (episode_ids != sent_ids))
        if wrong.size:
            raise _broken(f"columns.episode_ids[{wrong[0]}]", f"{episode_ids[wrong[0]]}, "
                          f"expected {sent_ids[wrong[0]]} (request order)")
    return Rows(
        episode_ids=episode_ids,
        observations=_array(columns.observations, F64, (n, observation_dim), "observations"),
        rewards=_array(columns.rewards, F64, (n,), "rewards"),
        terminated=_flags(columns.terminated, n, "terminated"),
        truncated=_flags(columns.truncated, n, "truncated"),
        states=_array(columns.states, F64, (n, STATE_DIM), "states"),
        seeds=_array(columns.seeds, U64, (n,), "seeds") if kind == "reset" else None)


def _array(data, dtype, shape, name):
    expected = dtype.itemsize
    for size in shape:
        expected *= size
    if len(data) != expected:
        raise _broken(f"columns.{name}", f"{len(data)} bytes, expected {expected} "
                      f"({'x'.join(map(str, shape))} {dtype.name})")
    return np.frombuffer(data, dtype).reshape(shape)


def _flags(data, n, name):
    flags = _array(data, np.dtype(np.uint8), (n,), name)
    if data.translate(None, b"\x00\x01"):  # a byte other than 0 or 1
        row = int(np.argmax(flags > 1))
        raise _broken(f"columns.{name}[{row}]", f"{flags[row]}, expected 0 or 1")
    return flags.view(np.bool_)


def _broken(field, what):
    return EnvError(grpc.StatusCode.INTERNAL, f"the server's reply: {field}: {what}")
