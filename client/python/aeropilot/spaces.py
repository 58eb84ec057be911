"""A Gymnasium-compatible ``Box`` space (gymnasium itself is not a dependency)."""
import numpy as np


class Box:
    """A box in R^n: ``low <= x <= high`` elementwise, with ``shape`` and ``dtype``.

    ``names`` and ``units`` describe the dimensions when the server gave them.
    ``sample()`` draws uniformly inside finite bounds and from a normal
    (shifted exponential for half-open dimensions) where a bound is infinite,
    as Gymnasium does.
    """

    def __init__(self, low, high, shape=None, dtype=np.float64, seed=None,
                 names=None, units=None):
        self.dtype = np.dtype(dtype)
        if shape is None:
            shape = np.shape(low) if np.ndim(low) else np.shape(high)
        self.shape = tuple(int(n) for n in shape)
        self.low = np.broadcast_to(np.asarray(low, dtype=self.dtype), self.shape).copy()
        self.high = np.broadcast_to(np.asarray(high, dtype=self.dtype), self.shape).copy()
        if np.any(self.low > self.high):
            raise ValueError(f"Box: low {self.low} exceeds high {self.high}")
        self.names = tuple(names) if names is not None else None
        self.units = tuple(units) if units is not None else None
        self._np_random = np.random.default_rng(seed)

    def seed(self, seed=None):
        """Re-seeds the generator used by sample()."""
        self._np_random = np.random.default_rng(seed)
        return [seed]

    @property
    def np_random(self):
        return self._np_random

    def sample(self):
        rng = self._np_random
        low_finite = np.isfinite(self.low)
        high_finite = np.isfinite(self.high)
        bounded = low_finite & high_finite
        out = np.empty(self.shape, dtype=self.dtype)
        out[bounded] = rng.uniform(self.low[bounded], self.high[bounded])
        only_low = low_finite & ~high_finite
        out[only_low] = self.low[only_low] + rng.exponential(size=only_low.sum())
        only_high = ~low_finite & high_finite
        out[only_high] = self.high[only_high] - rng.exponential(size=only_high.sum())
        unbounded = ~low_finite & ~high_finite
        out[unbounded] = rng.normal(size=unbounded.sum())
        return out

    def contains(self, x):
        x = np.asarray(x)
        if x.shape != self.shape or not np.can_cast(x.dtype, self.dtype, casting="same_kind"):
            return False
        return bool(np.all(x >= self.low) and np.all(x <= self.high))

    def __contains__(self, x):
        return self.contains(x)

    def is_bounded(self):
        return bool(np.all(np.isfinite(self.low)) and np.all(np.isfinite(self.high)))

    def __eq__(self, other):
        return (isinstance(other, Box) and self.shape == other.shape
                and self.dtype == other.dtype
                and np.array_equal(self.low, other.low)
                and np.array_equal(self.high, other.high))

    def __repr__(self):
        return f"Box({self.low}, {self.high}, {self.shape}, {self.dtype})"
