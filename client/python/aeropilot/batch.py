"""The vector env's messages: building its Session requests and unpacking
their replies into arrays and Gymnasium's batched infos (each key ``k`` with
its bool mask ``_k``). The only place that touches per-episode protobuf
items for a batch, so that another wire form of the batch changes this file.
"""
import re

import numpy as np

from aeropilot import options as opts
from aeropilot import results
from aeropilot.errors import error_from_status
from aeropilot.v1 import env_pb2


def reset_request(episode_ids, option_list, seeds):
    """A SessionRequest resetting ``episode_ids`` (0: create), the k-th with
    option_list[k] (checked options) and seeds[k] (None: the server's pick)."""
    request = env_pb2.SessionRequest()
    add = request.reset.episodes.add
    for episode_id, options, seed in zip(episode_ids, option_list, seeds):
        add(episode_id=episode_id, options=opts.to_proto(options, seed))
    return request


def step_request(episode_ids, physical):
    """A SessionRequest stepping ``episode_ids`` with the rows of ``physical``."""
    request = env_pb2.SessionRequest()
    add = request.step.steps.add  # built in place: no per-item objects or copy
    for episode_id, row in zip(episode_ids, np.asarray(physical, dtype=np.float64).tolist()):
        add(episode_id=episode_id, action=row)
    return request


def items(kind, reply):
    """The per-episode results of a reset or step reply, in request order."""
    return reply.episodes if kind == "reset" else reply.results


def unpack(result_items, observation_dim):
    """(raw observations (n, dim), rewards, terminated, truncated, infos) of
    EpisodeResults; infos holds the state keys, step and episode_id."""
    raw = results.batch_observations(result_items, observation_dim)
    rewards, terminated, truncated = results.batch_outcomes(result_items)
    infos = results.batch_infos(result_items)
    del infos["seed"]  # set at reset only: the vector env keeps each sub-env's
    return raw, rewards, terminated, truncated, infos


def with_masks(infos):
    """Adds an all-true mask ``_k`` to every key ``k`` that has none."""
    for key in [k for k in infos if not k.startswith("_")]:
        if "_" + key not in infos:
            infos["_" + key] = np.ones(len(infos[key]), dtype=bool)
    return infos


def take_infos(infos, positions):
    """The rows ``positions`` of batched infos (masks dropped)."""
    return {k: v[positions] for k, v in infos.items() if not k.startswith("_")}


def put_infos(infos, rows, positions):
    """Writes the rows of ``rows`` (batched infos) at ``positions`` of ``infos``."""
    for key, values in rows.items():
        infos[key][positions] = values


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


def name_sub_env(error, env_ids):
    """The server counts items within the request; when only some sub-envs were
    in it, say which sub-env item k was."""
    env_ids = list(np.asarray(env_ids).tolist())
    match = re.match(r"(steps|episodes)\[(\d+)\]", error.message)
    if env_ids == list(range(len(env_ids))) or not match or int(match.group(2)) >= len(env_ids):
        return error
    return error_from_status(error.code, f"{error.message} ({match.group(0)} is sub-env "
                                         f"{env_ids[int(match.group(2))]})")
