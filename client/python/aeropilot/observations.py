"""The observation space an env shows its user, and the rule that keeps every
observation finite and inside it.

The box is the server's (GetSpec: the sim's observation space, finite bounds
far past anything a flying, not diverged, episode reaches); the client adds
no bounds of its own.

The rule, applied to every observation a reset or step returns:
  1. a non-finite component (a diverged state: NaN or inf) takes that
     component's value in the previous observation of the episode (at reset,
     where there is none, the box's centre);
  2. the result is clipped into the box.
So a diverged episode's last observation is its last finite one, clipped. The
raw state, non-finite values included, is in ``info`` (keys alpha, q, mach, h,
az, az_ref, ...), and ``info["observation_clipped"]`` says whether the rule
changed the observation.
"""
import math

import gymnasium
import numpy as np



class ObservationMap:
    """``space``: the finite observation Box; ``finite(raw, previous)``: the rule
    above for one observation (shape (d,)) or a batch (shape (n, d))."""

    def __init__(self, server_space, names):
        low = server_space.low.astype(np.float64).copy()
        high = server_space.high.astype(np.float64).copy()
        for i, name in enumerate(names):
            if not math.isfinite(low[i]) or not math.isfinite(high[i]):
                raise ValueError(f"observation dimension {name!r}: the server publishes no finite "
                                 f"bound ({low[i]}, {high[i]}); this client needs a finite box")
        self.names = tuple(names)
        self.space = gymnasium.spaces.Box(low, high, dtype=np.float64)
        self.centre = (low + high) / 2.0
        self._bounds = list(zip(low.tolist(), high.tolist()))
        self._tiled = None  # (low, high) of the last batch shape finite_rows saw

    def finite_one(self, values, previous=None):
        """finite() of one observation given as a list of floats (the hot path
        of AirframeEnv.step: plain comparisons first, numpy only if needed)."""
        for v, (lo, hi) in zip(values, self._bounds):
            if not lo <= v <= hi:  # also false for NaN
                return self.finite(values, previous)
        return np.array(values, dtype=np.float64), False

    def finite_rows(self, raw, previous_rows):
        """finite() of a batch (n, d), whose fallback ``previous_rows()`` (the
        (n, d) previous observations) is asked for only if a value is not
        finite. Returns a new array (never ``raw``, which may be read-only)
        and a bool per row."""
        low, high = self._bounds_of(raw.shape)
        bad = ~np.isfinite(raw)
        any_bad = bad.any()
        if any_bad:
            raw = np.where(bad, previous_rows(), raw)
        # maximum/minimum against bounds of the batch's own shape: numpy's
        # clip, or broadcasting a (d,) bound, loops per row (10-30x slower).
        clipped = np.maximum(raw, low)
        np.minimum(clipped, high, out=clipped)
        if not any_bad and np.array_equal(clipped, raw):
            return clipped, np.zeros(raw.shape[0], dtype=bool)
        changed = (clipped != raw) | bad
        per_row = changed[:, 0].copy()
        for j in range(1, changed.shape[1]):  # over the d dimensions, not the rows
            per_row |= changed[:, j]
        return clipped, per_row

    def _bounds_of(self, shape):
        if self._tiled is None or self._tiled[0].shape != shape:
            self._tiled = (np.broadcast_to(self.space.low, shape).copy(),
                           np.broadcast_to(self.space.high, shape).copy())
        return self._tiled

    def finite(self, raw, previous=None):
        """(observation inside the space, whether the rule changed ``raw``)."""
        raw = np.asarray(raw, dtype=np.float64)
        fallback = self.centre if previous is None else previous
        bad = ~np.isfinite(raw)
        out = np.where(bad, fallback, raw) if bad.any() else raw.copy()
        clipped = np.clip(out, self.space.low, self.space.high)
        changed = bad | (clipped != out)
        if raw.ndim == 1:
            return clipped, bool(changed.any())
        return clipped, changed.any(axis=1)
