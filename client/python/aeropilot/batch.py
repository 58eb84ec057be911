"""The vector env's batches: its Session requests in one of env.proto's two
forms of a batch, their replies as ``Rows`` of numpy arrays, and Gymnasium's
batched infos (each key ``k`` with its bool mask ``_k``).

The forms: columnar (ResetColumns / StepColumns / ResultColumns: packed
arrays, no Python code per episode; aeropilot.columns), the default against
a server that has it, and per-episode (one sub-message per episode) for
servers that predate columns. ``choose_form`` decides by a probe.
"""
import re

import grpc
import numpy as np

from aeropilot import columns
from aeropilot import results
from aeropilot.columns import STATE_DIM, Rows
from aeropilot.errors import EnvError, error_from_status
from aeropilot.results import STATE_KEYS
from aeropilot.v1 import env_pb2

COLUMNS, PER_EPISODE = "columns", "per_episode"
FORMS = ("auto", COLUMNS, PER_EPISODE)


class ColumnarForm:
    """Requests and replies as packed arrays (aeropilot.columns)."""

    name = COLUMNS

    @staticmethod
    def reset(episode_ids, options, seeds, seeded):
        """A SessionRequest resetting ``episode_ids`` (uint64; 0 creates):
        ``options`` one EpisodeOptions for every row or a list of one per row
        (without seeds), ``seeds`` uint64 per row, used where ``seeded``."""
        shared = isinstance(options, env_pb2.EpisodeOptions)
        if seeded.all():
            return columns.reset_request(episode_ids, *_shared_or_rows(options, shared),
                                         seeds=seeds)
        if not seeded.any():
            return columns.reset_request(episode_ids, *_shared_or_rows(options, shared))
        # Some rows seeded, others left to the server: ResetColumns.seeds is
        # all or nothing, so the seeds go into per-episode options.
        rows = [options] * len(episode_ids) if shared else options
        return columns.reset_request(episode_ids, per_episode_options=[
            _with_seed(o, s) for o, s in zip(rows, _seed_list(seeds, seeded))])

    @staticmethod
    def step(episode_ids, actions):
        return columns.step_request(episode_ids, actions)

    @staticmethod
    def unpack(kind, reply, sent_ids, observation_dim):
        return columns.unpack(reply, sent_ids, observation_dim, kind)


class PerEpisodeForm:
    """Requests and replies with one sub-message per episode (servers without columns)."""

    name = PER_EPISODE

    @staticmethod
    def reset(episode_ids, options, seeds, seeded):
        rows = [options] * len(episode_ids) if isinstance(
            options, env_pb2.EpisodeOptions) else options
        request = env_pb2.SessionRequest()
        add = request.reset.episodes.add
        for episode_id, row, seed in zip(episode_ids.tolist(), rows, _seed_list(seeds, seeded)):
            add(episode_id=episode_id, options=_with_seed(row, seed))
        return request

    @staticmethod
    def step(episode_ids, actions):
        request = env_pb2.SessionRequest()
        add = request.step.steps.add  # built in place: no per-item objects or copy
        for episode_id, row in zip(episode_ids.tolist(),
                                   np.asarray(actions, dtype=np.float64).tolist()):
            add(episode_id=episode_id, action=row)
        return request

    @staticmethod
    def unpack(kind, reply, sent_ids, observation_dim):
        items = reply.episodes if kind == "reset" else reply.results
        if len(items) != len(sent_ids):
            raise EnvError(grpc.StatusCode.INTERNAL, f"the server's reply: {len(items)} "
                           f"results, expected {len(sent_ids)} (the request's items)")
        rewards, terminated, truncated = results.batch_outcomes(items)
        return Rows(
            episode_ids=np.array([r.episode_id for r in items], dtype=np.uint64),
            observations=results.batch_observations(items, observation_dim),
            rewards=rewards, terminated=terminated, truncated=truncated,
            states=results.batch_states(items),
            seeds=np.array([r.seed for r in items], dtype=np.uint64) if kind == "reset"
            else None)


_FORMS = {COLUMNS: ColumnarForm, PER_EPISODE: PerEpisodeForm}


def choose_form(session, requested="auto"):
    """The form to talk in on ``session`` (a SessionStream): "per_episode" as
    asked, else a probe decides: a columnar reset of one new episode (closed
    again at once). A server that predates columns reads that request as an
    empty per-episode batch and answers INVALID_ARGUMENT: "auto" then falls
    back to the per-episode form, "columns" raises EnvError(UNIMPLEMENTED)."""
    if requested not in FORMS:
        raise ValueError(f"batch_form: expected one of {', '.join(FORMS)}, got {requested!r}")
    if requested == PER_EPISODE:
        return PerEpisodeForm
    session.send_request(columns.reset_request(np.zeros(1, np.uint64), env_pb2.EpisodeOptions()))
    reply = session.receive()
    if isinstance(reply, EnvError) and reply.code != grpc.StatusCode.INVALID_ARGUMENT:
        raise reply
    if isinstance(reply, EnvError) or not columns.has_columns(reply) or reply.columns.rows != 1:
        if requested == "auto":
            return PerEpisodeForm
        raise EnvError(grpc.StatusCode.UNIMPLEMENTED,
                       "batch_form: 'columns', but the server does not take columnar batches "
                       "(it predates them; use 'auto' or 'per_episode')")
    probe_id = int(np.frombuffer(reply.columns.episode_ids, columns.U64)[0])
    session.call("close", env_pb2.CloseRequest(episode_ids=[probe_id]))
    return ColumnarForm


def merge(parts, n):
    """One Rows of ``n`` rows from ``parts``, pairs (positions, Rows) that
    together cover every row once (e.g. a NEXT_STEP batch's resets and steps);
    seeds are not merged (None)."""
    if len(parts) == 1:
        positions, rows = parts[0]
        if len(positions) == n and np.array_equal(positions, np.arange(n)):
            return rows._replace(seeds=None)
    first = parts[0][1]
    merged = Rows(*(np.empty((n,) + field.shape[1:], field.dtype) if field is not None else None
                    for field in first._replace(seeds=None)))
    for positions, rows in parts:
        for out, field in zip(merged[:-1], rows[:-1]):
            out[positions] = field
    return merged


def state_infos(rows):
    """Batched infos of Rows: the state keys (columns of ``rows.states``, no
    copy), step (int64) and episode_id."""
    states = rows.states
    infos = {key: states[:, j] for j, key in enumerate(STATE_KEYS)}
    infos["step"] = states[:, STATE_DIM - 1].astype(np.int64)
    infos["episode_id"] = rows.episode_ids
    return infos


def with_masks(infos):
    """Adds the mask ``_k`` of every key ``k`` that has none: all true, one
    read-only array shared by those keys."""
    keys = [k for k in infos if not k.startswith("_") and "_" + k not in infos]
    if keys:
        everywhere = np.ones(len(infos[keys[0]]), dtype=bool)
        everywhere.flags.writeable = False
        for key in keys:
            infos["_" + key] = everywhere
    return infos


def take_infos(infos, positions):
    """The rows ``positions`` of batched infos (masks dropped)."""
    return {k: v[positions] for k, v in infos.items() if not k.startswith("_")}


def replace_rows(infos, rows, positions):
    """Batched infos with the rows ``positions`` of each key of ``rows`` (infos
    of those rows) replaced; new arrays, ``infos``' own are not written."""
    out = dict(infos)
    for key, values in rows.items():
        replaced = infos[key].copy()
        replaced[positions] = values
        out[key] = replaced
    return out


def scatter_infos(infos, positions, n):
    """Batched infos with one row per entry of ``positions``, spread over n rows
    (zeros elsewhere), masks true at ``positions`` only."""
    out = {}
    mask = np.zeros(n, dtype=bool)
    mask[positions] = True
    for key, values in infos.items():
        if key.startswith("_"):
            continue
        spread = np.zeros((n,) + values.shape[1:], dtype=values.dtype)
        spread[positions] = values
        out[key], out["_" + key] = spread, mask.copy()
    return out


# The server names a row of a request as its first index: "steps[1].action"
# (per-episode), "columns.actions[1]" or "columns.episode_ids[1]" (columnar).
_ROW = re.compile(r"^([A-Za-z_.]+)\[(\d+)\]")


def name_sub_env(error, env_ids):
    """The server counts rows within the request; when only some sub-envs were
    in it, say which sub-env row k was."""
    env_ids = np.asarray(env_ids)
    match = _ROW.match(error.message)
    if (not match or int(match.group(2)) >= len(env_ids)
            or np.array_equal(env_ids, np.arange(len(env_ids)))):
        return error
    return error_from_status(error.code, f"{error.message} ({match.group(0)} is sub-env "
                                         f"{env_ids[int(match.group(2))]})")


def _shared_or_rows(options, shared):
    return (options, None) if shared else (None, options)


def _seed_list(seeds, seeded):
    return [int(s) if given else None for s, given in zip(seeds.tolist(), seeded.tolist())]


def _with_seed(options, seed):
    if seed is None:
        return options
    seeded = env_pb2.EpisodeOptions()
    seeded.CopyFrom(options)
    seeded.seed = seed
    return seeded
