"""The action space an env shows its user, and its translation to the server's actions.

Physical actions are what the server takes: (K_DC, K_A, K_I, K_g) or
(delta_c [rad]), bounded by the server's GetSpec. Normalised actions are the
same box mapped affinely onto [-1, 1] per dimension (float32), the form
Gymnasium's checker and most learners (SB3, CleanRL) expect: -1 is the
server's low bound, +1 its high bound, and values outside [-1, 1] are clipped.
"""
import gymnasium
import numpy as np


class ActionMap:
    """``space``: the Box the user acts in; ``to_server(action)``: the physical
    action(s) for one action (shape (d,)) or a batch (shape (n, d))."""

    def __init__(self, physical_space, normalized):
        self.physical_space = physical_space
        self.normalized = bool(normalized)
        self._low = physical_space.low.astype(np.float64)
        self._half_range = (physical_space.high.astype(np.float64) - self._low) / 2.0
        if self.normalized:
            self.space = gymnasium.spaces.Box(-1.0, 1.0, physical_space.shape, np.float32)
        else:
            self.space = physical_space

    def to_server(self, action):
        """float64 physical action(s); the server clips physical actions to its bounds."""
        action = np.asarray(action, dtype=np.float64)
        if not self.normalized:
            return action
        return self._low + (np.clip(action, -1.0, 1.0) + 1.0) * self._half_range

    def from_physical(self, physical):
        """The user-space action that maps onto ``physical`` (e.g. a Policy's gains)."""
        physical = np.asarray(physical, dtype=np.float64)
        if not self.normalized:
            return physical
        return ((physical - self._low) / self._half_range - 1.0).astype(np.float32)
