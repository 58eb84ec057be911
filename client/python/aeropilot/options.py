"""Episode option keys of the Python API and their translation to EpisodeOptions.

Ranges are checked by the server (its message names the field); here only
what a protobuf message cannot carry is checked: unknown keys, the spelling
of the enum-like keys, integer-ness and signs of the unsigned fields.
"""
import numbers

from aeropilot.v1 import env_pb2

# The divergence rule (alpha_limit_deg, reward_floor, diverged_step_reward) is the
# server's: it decides terminated and the reward; the client only passes them on.
FLOAT_KEYS = ("alpha0_deg", "mach0", "h0_m", "command_mps2",
              "alpha_limit_deg", "reward_floor", "diverged_step_reward")
UINT_KEYS = ("substeps", "max_steps")
REWARDS = {"shaped": env_pb2.REWARD_VARIANT_SHAPED,
           "unshaped": env_pb2.REWARD_VARIANT_UNSHAPED}
ACTION_MODES = {"gains": env_pb2.ACTION_MODE_GAINS, "fin": env_pb2.ACTION_MODE_FIN}
OPTION_KEYS = FLOAT_KEYS + ("reward", "action_mode") + UINT_KEYS + ("aero_scale",)
AERO_SCALE_ORDER = ("a_a", "a_n", "b_n", "c_n", "d_n", "a_m", "b_m", "c_m", "d_m")

_UINT32_MAX = 2**32 - 1
_UINT64_MAX = 2**64 - 1


def check_options(options, where="options"):
    """Returns a validated copy of an options mapping; ValueError names the key."""
    if options is None:
        return {}
    if not hasattr(options, "items"):
        raise ValueError(f"{where}: expected a dict of episode options, got {type(options).__name__}")
    checked = {}
    for key, value in options.items():
        if key not in OPTION_KEYS:
            raise ValueError(f"{where}: unknown option key {key!r} "
                             f"(known: {', '.join(OPTION_KEYS)})")
        checked[key] = _check_value(key, value)
    return checked


def _check_value(key, value):
    if key in FLOAT_KEYS:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ValueError(f"{key}: expected a number, got {value!r}")
        return float(value)
    if key in UINT_KEYS:
        return _check_uint(key, value, _UINT32_MAX)
    if key == "reward":
        if value not in REWARDS:
            raise ValueError(f"reward: expected one of {sorted(REWARDS)}, got {value!r}")
        return value
    if key == "action_mode":
        if value not in ACTION_MODES:
            raise ValueError(f"action_mode: expected one of {sorted(ACTION_MODES)}, got {value!r}")
        return value
    # aero_scale: its length and values are the server's to judge.
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ValueError(f"aero_scale: expected {len(AERO_SCALE_ORDER)} numbers "
                         f"({' '.join(AERO_SCALE_ORDER)}), got {value!r}")
    factors = []
    for i, factor in enumerate(value):
        if isinstance(factor, bool) or not isinstance(factor, numbers.Real):
            raise ValueError(f"aero_scale[{i}]: expected a number, got {factor!r}")
        factors.append(float(factor))
    return factors


def _check_uint(key, value, maximum):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        if isinstance(value, numbers.Real) and float(value).is_integer():
            value = int(value)
        else:
            raise ValueError(f"{key}: expected an integer, got {value!r}")
    value = int(value)
    if not 0 <= value <= maximum:
        raise ValueError(f"{key}: {value} is outside [0, {maximum}]")
    return value


def check_seed(seed, where="seed"):
    """None or a seed in [0, 2^64); ValueError otherwise."""
    if seed is None:
        return None
    return _check_uint(where, seed, _UINT64_MAX)


def to_proto(options, seed=None):
    """EpisodeOptions from checked options (see check_options) and a seed."""
    message = env_pb2.EpisodeOptions()
    if seed is not None:
        message.seed = seed
    for key, value in options.items():
        if key == "reward":
            message.reward = REWARDS[value]
        elif key == "action_mode":
            message.action_mode = ACTION_MODES[value]
        elif key == "aero_scale":
            message.aero_scale.extend(value)
        else:
            setattr(message, key, value)
    return message


def from_proto(message):
    """The options in effect as a dict with the Python API's keys and values."""
    options = {}
    for key in FLOAT_KEYS + UINT_KEYS:
        if message.HasField(key):
            options[key] = getattr(message, key)
    for key, names in (("reward", REWARDS), ("action_mode", ACTION_MODES)):
        value = getattr(message, key)
        for name, enum_value in names.items():
            if value == enum_value:
                options[key] = name
    if len(message.aero_scale):
        options["aero_scale"] = list(message.aero_scale)
    if message.HasField("seed"):
        options["seed"] = message.seed
    return options
