"""The episode seeds of a vector env's sub-envs after their first seeded reset.

Gymnasium's rule, which AirframeEnv follows: ``reset(seed=s)`` seeds the
env's generator ``np_random`` (``numpy.random.default_rng(s)``), and each
later unseeded reset draws its episode's seed from it
(``integers(0, 2**63)``). A vector env keeps one such generator per sub-env,
so that its sub-envs see what N single AirframeEnvs in Gymnasium's
SyncVectorEnv see.

Drawing one seed at a time would be a Python call per resetting sub-env. A
generator's int64 draws below 2^63 take one 64-bit output each, so a block of
draws is the same sequence as as many single draws: each sub-env's seeds are
drawn ``BLOCK`` at a time into a matrix, and an auto-reset of many sub-envs
takes its seeds from it with one indexing operation.
"""
import numpy as np

SEED_DRAW_HIGH = 2**63  # AirframeEnv's: seeds drawn by a seeded env lie in [0, 2^63)
BLOCK = 64


class SubEnvSeeds:
    """``seed(env_ids, seeds)`` (re)seeds sub-envs' generators; ``draw(env_ids)``
    -> (uint64 seeds, bool seeded): the next seed of each seeded sub-env
    (0 and False where the sub-env was never seeded: the server picks)."""

    def __init__(self, num_envs):
        self._generators = [None] * num_envs
        self._drawn = np.zeros((num_envs, BLOCK), dtype=np.uint64)
        self._next = np.full(num_envs, BLOCK, dtype=np.int64)  # BLOCK: draw a new block
        self.seeded = np.zeros(num_envs, dtype=bool)

    def seed(self, env_ids, seeds):
        """Seeds the generators of ``env_ids`` with ``seeds`` (ints, one each)."""
        for i, s in zip(np.asarray(env_ids).tolist(), seeds):
            self._generators[i] = np.random.default_rng(s)
        self._next[env_ids] = BLOCK
        self.seeded[env_ids] = True

    def draw(self, env_ids):
        env_ids = np.asarray(env_ids)
        seeded = self.seeded[env_ids]
        seeds = np.zeros(len(env_ids), dtype=np.uint64)
        if not seeded.any():
            return seeds, seeded
        ids = env_ids[seeded]
        for i in ids[self._next[ids] == BLOCK].tolist():  # once per BLOCK episodes of a sub-env
            self._drawn[i] = self._generators[i].integers(0, SEED_DRAW_HIGH, size=BLOCK)
            self._next[i] = 0
        seeds[seeded] = self._drawn[ids, self._next[ids]]
        self._next[ids] += 1
        return seeds, seeded
