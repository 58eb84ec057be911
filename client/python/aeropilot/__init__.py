"""Python client of the aeropilot airframe environment service.

``AirframeEnv`` is one episode behind the Gymnasium API, ``VectorAirframeEnv``
many episodes over one ``Session`` stream with numpy arrays in and out, and
``get_spec`` the server's description of spaces, options and limits, and
``Policy`` a trained actor loaded from a checkpoint. Server errors are raised
as ``EnvError`` (``InvalidArgumentError`` for bad input).
"""
import os as _os

# The generated protobuf modules (built from proto/ by the build or by
# generate_stubs.sh) live in _proto/aeropilot/v1 and import each other as
# ``aeropilot.v1.<name>_pb2``: adding _proto/aeropilot to this package's path
# makes ``aeropilot.v1`` resolve there without rewriting generated code.
__path__.append(_os.path.join(_os.path.dirname(__file__), "_proto", "aeropilot"))

try:
    from aeropilot.v1 import env_pb2 as _env_pb2  # noqa: F401
except ImportError as _missing:  # pragma: no cover - depends on the build
    raise ImportError(
        "aeropilot: the generated protobuf modules are missing; build the "
        "project (cmake --build ...) or run client/python/generate_stubs.sh"
    ) from _missing

from aeropilot.errors import EnvError, InvalidArgumentError
from aeropilot.channel import ClientSecurity
from aeropilot.spaces import Box
from aeropilot.spec import EnvSpec, get_spec
from aeropilot.env import AirframeEnv
from aeropilot.vector_env import VectorAirframeEnv
from aeropilot.policy import Policy
from aeropilot.checkpoint import CheckpointError

__all__ = [
    "AirframeEnv",
    "Box",
    "CheckpointError",
    "ClientSecurity",
    "EnvError",
    "EnvSpec",
    "InvalidArgumentError",
    "Policy",
    "VectorAirframeEnv",
    "get_spec",
]
