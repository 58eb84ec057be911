"""Python client of the aeropilot airframe environment service.

``AirframeEnv`` is one episode as a ``gymnasium.Env`` (registered as
``aeropilot/Airframe-v0`` and ``aeropilot/AirframeFin-v0`` by ``import
aeropilot``), ``VectorAirframeEnv`` many episodes over one ``Session`` stream as
a ``gymnasium.vector.VectorEnv`` (numpy arrays in and out in the columnar form
of the batch, with step_async/step_wait and EnvPool-style send/recv),
``get_spec`` the server's description of spaces, options and limits,
``Policy`` a trained actor loaded from a checkpoint and ``fly_policy`` one
episode flown with it. Server errors are raised as ``EnvError``
(``InvalidArgumentError`` for bad input). Usage: docs/python.md.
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
        "aeropilot: the generated protobuf modules are missing; install the "
        "package (pip install ./client/python, which generates them) or, to use "
        "the source tree on PYTHONPATH, build the project (cmake --build ...) or "
        "run client/python/generate_stubs.sh"
    ) from _missing

# The public names are imported on first use (PEP 562): aeropilot.v1 and
# aeropilot.evaluation then import without Gymnasium, as the aeropilot-eval
# wrapper runs them from the source tree with Debian's python3.
_EXPORTS = {
    "AirframeEnv": "aeropilot.env",
    "CheckpointError": "aeropilot.checkpoint",
    "ClientSecurity": "aeropilot.channel",
    "ENV_IDS": "aeropilot.registration",
    "EnvError": "aeropilot.errors",
    "EnvSpec": "aeropilot.spec",
    "InvalidArgumentError": "aeropilot.errors",
    "Policy": "aeropilot.policy",
    "VectorAirframeEnv": "aeropilot.vector_env",
    "fly_policy": "aeropilot.fly",
    "get_spec": "aeropilot.spec",
    "register_envs": "aeropilot.registration",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'aeropilot' has no attribute {name!r}")
    import importlib
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))


try:
    import gymnasium as _gymnasium  # noqa: F401
except ImportError:  # pragma: no cover - only the source tree on Debian's python3
    _gymnasium = None
if _gymnasium is not None:
    # gymnasium.make("aeropilot/Airframe-v0", ...) after `import aeropilot`.
    from aeropilot.registration import register_envs as _register_envs
    _register_envs()
