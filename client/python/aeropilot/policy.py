"""A trained actor as a numpy policy, loaded from a checkpoint (docs/checkpoint-format.md).

Same computation as the C++ aeropilot::nn::Policy: observation normalisation
in float64, then the ReLU/tanh network in float32, then the action map in
float64; results agree with it within 1e-5 relative.
"""
import math

import numpy as np

from aeropilot import checkpoint
from aeropilot.checkpoint import CheckpointError

_KINDS = ("aeropilot.policy", "aeropilot.trainer_state")
# metadata.format_version (docs/checkpoint-format.md): 1 (or absent) has no
# decision interval and means 1; 2 records policy.decision_interval.
_FORMAT_VERSIONS = (1, 2)


class Policy:
    """Observation (what EpisodeResult.observation / AirframeEnv obs holds) ->
    action in physical units (what AirframeEnv.step takes).

    ``Policy.load(path)`` or ``Policy.from_bytes(data)``; ``policy(obs)`` or
    ``policy.act(obs)`` for one observation (shape (obs_dim,)) or a batch
    (shape (n, obs_dim)). Attributes: action_mode ("gains"/"fin"),
    observation_size, action_size, layers, action_names, info (provenance),
    decision_interval (control steps each action is held before the actor is
    asked again, as trained; 1 for checkpoints of format version 1).
    """

    def __init__(self, weights, biases, offset, scale, action_map, action_mode, info=None,
                 decision_interval=1):
        self.weights = [np.asarray(w, dtype=np.float32) for w in weights]
        self.biases = [np.asarray(b, dtype=np.float32) for b in biases]
        self.offset = np.asarray(offset, dtype=np.float64)
        self.scale = np.asarray(scale, dtype=np.float64)
        self.action_mode = action_mode
        self.info = dict(info or {})
        self.decision_interval = decision_interval
        self._low = np.array([d["low"] for d in action_map], dtype=np.float64)
        self._high = np.array([d["high"] for d in action_map], dtype=np.float64)
        self._log = np.array([d.get("scale", "linear") == "log" for d in action_map])
        self.action_names = tuple(d.get("name", f"a{i}") for i, d in enumerate(action_map))
        self._check()

    @classmethod
    def load(cls, path):
        metadata, tensors = checkpoint.load(path)
        return cls._from_parts(metadata, tensors, str(path))

    @classmethod
    def from_bytes(cls, data):
        metadata, tensors = checkpoint.parse(data)
        return cls._from_parts(metadata, tensors, "checkpoint")

    @classmethod
    def _from_parts(cls, metadata, tensors, where):
        if metadata.get("kind") not in _KINDS:
            raise CheckpointError(f"{where}: metadata.kind {metadata.get('kind')!r} "
                                  f"is not one of {_KINDS}")
        p = metadata.get("policy")
        if not isinstance(p, dict):
            raise CheckpointError(f"{where}: no 'policy' metadata")
        decision_interval = _decision_interval(metadata, p, where)
        try:
            if p.get("hidden_activation", "relu") != "relu" or \
                    p.get("output_activation", "tanh") != "tanh":
                raise CheckpointError(f"{where}: only relu hidden / tanh output actors are supported")
            layers = [int(n) for n in p["layers"]]
            weights, biases = [], []
            for l in range(len(layers) - 1):
                weights.append(_tensor(tensors, f"actor/w{l}", (layers[l + 1], layers[l]), where))
                biases.append(_tensor(tensors, f"actor/b{l}", (layers[l + 1],), where))
            norm = p["normalisation"]
            return cls(weights, biases, norm["offset"], norm["scale"], p["action_map"],
                       p["action_mode"], p.get("info"), decision_interval)
        except (KeyError, TypeError) as error:
            raise CheckpointError(f"{where}: bad policy metadata: {error!r}") from None
        except ValueError as error:
            if isinstance(error, CheckpointError):
                raise
            raise CheckpointError(f"{where}: {error}") from None

    def _check(self):
        if isinstance(self.decision_interval, bool) or not isinstance(self.decision_interval, int) \
                or self.decision_interval < 1:
            raise ValueError(f"policy.decision_interval: expected an integer >= 1, "
                             f"got {self.decision_interval!r}")
        if self.action_mode not in ("gains", "fin"):
            raise ValueError(f"policy.action_mode: {self.action_mode!r} is not gains|fin")
        if not self.weights:
            raise ValueError("policy.actor: empty network")
        for l in range(1, len(self.weights)):
            if self.weights[l].shape[1] != self.weights[l - 1].shape[0]:
                raise ValueError(f"policy.actor: layer {l} takes {self.weights[l].shape[1]} "
                                 f"inputs, layer {l - 1} gives {self.weights[l - 1].shape[0]}")
        if self.offset.shape != (self.observation_size,) or self.scale.shape != self.offset.shape:
            raise ValueError(f"policy.normalisation: {self.offset.size} offsets and "
                             f"{self.scale.size} scales for an actor with "
                             f"{self.observation_size} inputs")
        if not np.all(np.isfinite(self.scale) & (self.scale > 0)) or \
                not np.all(np.isfinite(self.offset)):
            raise ValueError("policy.normalisation: scales must be finite and > 0, offsets finite")
        if self._low.size != self.action_size:
            raise ValueError(f"policy.action_map: {self._low.size} dimensions for an actor "
                             f"with {self.action_size} outputs")
        for i in range(self.action_size):
            low, high = self._low[i], self._high[i]
            if not (math.isfinite(low) and math.isfinite(high) and low < high):
                raise ValueError(f"policy.action_map[{i}]: need finite low < high")
            if self._log[i] and not (low * high > 0):
                raise ValueError(f"policy.action_map[{i}]: a log scale needs nonzero "
                                 f"bounds of one sign")

    @property
    def observation_size(self):
        return self.weights[0].shape[1]

    @property
    def action_size(self):
        return self.weights[-1].shape[0]

    @property
    def layers(self):
        return [self.observation_size] + [w.shape[0] for w in self.weights]

    def squashed(self, observations):
        """The actor's tanh output u in [-1, 1], shape (n, action_size), float32."""
        obs = np.asarray(observations, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[1] != self.observation_size:
            raise ValueError(f"observation: expected {self.observation_size} values per row, "
                             f"got shape {obs.shape}")
        x = ((obs - self.offset) / self.scale).astype(np.float32)
        last = len(self.weights) - 1
        for l, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = x @ w.T + b
            x = np.tanh(x) if l == last else np.maximum(x, np.float32(0.0))
        return x

    def act(self, observation):
        """Physical action(s) for one observation or a batch of them."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        actions = self.unsquash(self.squashed(obs[None, :] if single else obs))
        return actions[0] if single else actions

    __call__ = act

    def unsquash(self, u):
        """The action map: physical actions for u in [-1, 1], shape (n, action_size), float64
        (e.g. for an average of several actors' ``squashed`` outputs)."""
        u = np.asarray(u, dtype=np.float64)
        s = 0.5 * (np.clip(u, -1.0, 1.0) + 1.0)
        linear = self._low + (self._high - self._low) * s
        with np.errstate(divide="ignore", invalid="ignore"):
            lo, hi = np.log(np.abs(self._low)), np.log(np.abs(self._high))
            logged = np.sign(self._low) * np.exp(lo + (hi - lo) * s)
        return np.where(self._log, logged, linear)

    def __repr__(self):
        return (f"Policy(layers={self.layers}, action_mode={self.action_mode!r}, "
                f"decision_interval={self.decision_interval})")


def _decision_interval(metadata, policy, where):
    version = metadata.get("format_version", 1)
    if version not in _FORMAT_VERSIONS or isinstance(version, bool):
        raise CheckpointError(f"{where}: metadata.format_version: {version!r} is not supported "
                              f"(this reader knows {_FORMAT_VERSIONS[0]}..{_FORMAT_VERSIONS[-1]})")
    if version == 1:
        return 1
    interval = policy.get("decision_interval")
    if isinstance(interval, bool) or not isinstance(interval, int) or interval < 1:
        raise CheckpointError(f"{where}: policy.decision_interval: expected an integer >= 1 "
                              f"(format version 2), got {interval!r}")
    return interval


def _tensor(tensors, name, shape, where):
    if name not in tensors:
        raise CheckpointError(f"{where}: tensor '{name}' is missing")
    array = tensors[name]
    if array.dtype != np.float32:
        raise CheckpointError(f"{where}: tensor '{name}' is {array.dtype}, expected f32")
    if array.shape != shape:
        raise CheckpointError(f"{where}: tensor '{name}' has shape {list(array.shape)}, "
                              f"expected {list(shape)}")
    return array
