"""The server's description of spaces, options and limits (GetSpec)."""
import math

import gymnasium
import numpy as np

from aeropilot.channel import env_stub, open_channel
from aeropilot.errors import rpc_errors
from aeropilot.v1 import env_pb2


class EnvSpec:
    """A GetSpecResponse in Python terms.

    ``dt`` [s], ``episode_steps``, ``server_version``; ``options`` maps each
    option name to a dict (unit, description, default, min, max; default is
    None where the server draws the value); ``limits`` is a dict of the
    server's limits; ``proto`` is the raw response.
    """

    def __init__(self, response):
        self.proto = response
        self.dt = response.dt
        self.episode_steps = response.episode_steps
        self.server_version = response.server_version
        self.options = {
            o.name: {"unit": o.unit, "description": o.description,
                     "default": None if math.isnan(o.default_value) else o.default_value,
                     "min": o.min, "max": o.max}
            for o in response.options
        }
        limits = response.limits
        self.limits = {field.name: getattr(limits, field.name)
                       for field in limits.DESCRIPTOR.fields}

    def observation_space(self, action_mode="gains"):
        """The server's observation Box of an action mode ("gains" or "fin"),
        infinite bounds included (AirframeEnv's space is the finite one of
        aeropilot.observations)."""
        return _box(self._observation(action_mode))

    def action_space(self, action_mode="gains"):
        """The server's (physical) action Box of an action mode ("gains" or "fin")."""
        return _box(self._action(action_mode))

    def observation_names(self, action_mode="gains"):
        """(names, units) of the observation's dimensions."""
        dims = self._observation(action_mode).dims
        return tuple(d.name for d in dims), tuple(d.unit for d in dims)

    def action_names(self, action_mode="gains"):
        """(names, units) of the action's dimensions."""
        dims = self._action(action_mode).dims
        return tuple(d.name for d in dims), tuple(d.unit for d in dims)

    def _observation(self, action_mode):
        return self._pick(action_mode, self.proto.observation_gains, self.proto.observation_fin)

    def _action(self, action_mode):
        return self._pick(action_mode, self.proto.action_gains, self.proto.action_fin)

    @staticmethod
    def _pick(action_mode, gains, fin):
        if action_mode == "gains":
            return gains
        if action_mode == "fin":
            return fin
        raise ValueError(f"action_mode: expected 'gains' or 'fin', got {action_mode!r}")

    def __repr__(self):
        return (f"EnvSpec(dt={self.dt}, episode_steps={self.episode_steps}, "
                f"options={sorted(self.options)}, server_version={self.server_version!r})")


def _box(space):
    return gymnasium.spaces.Box(low=np.array([d.low for d in space.dims]),
                                high=np.array([d.high for d in space.dims]), dtype=np.float64)


def fetch_spec(stub, target=None, timeout=None):
    with rpc_errors(target):
        return EnvSpec(stub.GetSpec(env_pb2.GetSpecRequest(), timeout=timeout))


def get_spec(target="localhost:50051", timeout=10.0, security=None):
    """The EnvSpec of the server at ``target`` (EnvError if it cannot answer);
    ``security``: an aeropilot.ClientSecurity for TLS / token servers."""
    with open_channel(target, security) as channel:
        return fetch_spec(env_stub(channel), target, timeout)
