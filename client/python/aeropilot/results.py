"""EpisodeResult messages to Gymnasium observations and info dicts."""
import numpy as np

# The full-state keys of info, in State field order (SI units, radians).
STATE_KEYS = ("t", "alpha", "q", "theta", "mach", "h", "delta", "delta_dot",
              "az", "az_ref", "x_i", "az_cmd")


def observation(result):
    return np.array(result.observation, dtype=np.float64)


def info(result):
    """The state after the step (or at reset) plus step, seed and episode_id."""
    state = result.state
    out = {key: getattr(state, key) for key in STATE_KEYS}
    out["step"] = state.step
    out["seed"] = result.seed
    out["episode_id"] = result.episode_id
    return out


def batch_infos(results):
    """info() of many results as a dict of numpy arrays."""
    states = [r.state for r in results]
    out = {key: np.array([getattr(s, key) for s in states], dtype=np.float64)
           for key in STATE_KEYS}
    out["step"] = np.array([s.step for s in states], dtype=np.int64)
    out["seed"] = np.array([r.seed for r in results], dtype=np.uint64)
    out["episode_id"] = np.array([r.episode_id for r in results], dtype=np.uint64)
    return out
