"""EpisodeResult messages to Gymnasium observations and info dicts."""
import operator

import numpy as np

# The full-state keys of info, in State field order (SI units, radians).
STATE_KEYS = ("t", "alpha", "q", "theta", "mach", "h", "delta", "delta_dot",
              "az", "az_ref", "x_i", "az_cmd")
# attrgetter reads many fields in one C call: the batch paths below are the
# Python side's main cost for large vector envs.
_STATE_FIELDS = operator.attrgetter(*STATE_KEYS, "step")
_OUTCOME_FIELDS = operator.attrgetter("reward", "terminated", "truncated")


_INFO_KEYS = STATE_KEYS + ("step",)


def info(result):
    """The state after the step (or at reset) plus step, seed and episode_id."""
    out = dict(zip(_INFO_KEYS, _STATE_FIELDS(result.state)))
    out["seed"] = result.seed
    out["episode_id"] = result.episode_id
    return out


def batch_observations(results, dim):
    """The observations of many results as an (n, dim) array."""
    flat = np.fromiter((x for r in results for x in r.observation),
                       dtype=np.float64, count=len(results) * dim)
    return flat.reshape(len(results), dim)


def batch_outcomes(results):
    """(rewards, terminated, truncated) arrays of many results."""
    table = np.array(list(map(_OUTCOME_FIELDS, results)), dtype=np.float64).reshape(-1, 3)
    return table[:, 0].copy(), table[:, 1] != 0, table[:, 2] != 0


def batch_infos(results):
    """info() of many results as a dict of numpy arrays."""
    table = np.array(list(map(_STATE_FIELDS, [r.state for r in results])),
                     dtype=np.float64).reshape(-1, len(STATE_KEYS) + 1)
    out = {key: table[:, j].copy() for j, key in enumerate(STATE_KEYS)}
    out["step"] = table[:, -1].astype(np.int64)
    out["seed"] = np.array([r.seed for r in results], dtype=np.uint64)
    out["episode_id"] = np.array([r.episode_id for r in results], dtype=np.uint64)
    return out
