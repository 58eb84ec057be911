"""EpisodeResult messages to Gymnasium observations and info dicts."""
import operator

import numpy as np

from aeropilot.v1 import env_pb2

# The State message's fields in field-number order: the full-state keys of
# info (t, alpha, q, theta, mach, h, delta, delta_dot, az, az_ref, x_i,
# az_cmd; SI units, radians), then step. The columnar form's states matrix
# has these columns in this order.
_STATE_FIELD_NAMES = tuple(f.name for f in sorted(env_pb2.State.DESCRIPTOR.fields,
                                                  key=lambda f: f.number))
assert _STATE_FIELD_NAMES[-1] == "step"
STATE_KEYS = _STATE_FIELD_NAMES[:-1]
# attrgetter reads many fields in one C call: the batch paths below are the
# Python side's main cost for large vector envs.
_STATE_FIELDS = operator.attrgetter(*_STATE_FIELD_NAMES)
_OUTCOME_FIELDS = operator.attrgetter("reward", "terminated", "truncated")


_INFO_KEYS = _STATE_FIELD_NAMES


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


def batch_states(results):
    """The states of many results as an (n, 13) float64 array, columns in State
    field order (STATE_KEYS, then step): the columnar form's ResultColumns.states."""
    return np.array(list(map(_STATE_FIELDS, [r.state for r in results])),
                    dtype=np.float64).reshape(-1, len(STATE_KEYS) + 1)
