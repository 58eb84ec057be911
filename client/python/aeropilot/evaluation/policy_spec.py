"""--policy values: ``baseline``, ``gains:K_DC,K_A,K_I,K_g`` or a checkpoint PATH,
optionally prefixed by ``NAME=`` to label it in the report."""
import dataclasses
import math
import os

import aeropilot  # noqa: F401  (puts the generated aeropilot.v1 modules on the path)
from aeropilot.v1 import eval_pb2


@dataclasses.dataclass
class PolicySpec:
    name: str         # label in the report, figures and tables
    text: str         # the --policy value as given
    proto: object     # aeropilot.v1.Policy


def parse_policy(text):
    """PolicySpec for one --policy value; ValueError naming what is wrong."""
    name, sep, body = text.partition("=")
    if not sep or not name or "/" in name or os.sep in name:
        name, body = "", text
    if body == "baseline":
        proto = eval_pb2.Policy(baseline=eval_pb2.BaselinePolicy())
        name = name or "baseline"
    elif body.startswith("gains:"):
        parts = body[len("gains:"):].split(",")
        if len(parts) != 4:
            raise ValueError(f"--policy {text}: gains: needs 4 comma-separated values "
                             f"K_DC,K_A,K_I,K_g, got {len(parts)}")
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise ValueError(f"--policy {text}: gains must be numbers") from None
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"--policy {text}: gains must be finite")
        proto = eval_pb2.Policy(constant_gains=eval_pb2.GainVector(
            k_dc=values[0], k_a=values[1], k_i=values[2], k_g=values[3]))
        name = name or body
    else:
        if not os.path.isfile(body):
            raise ValueError(f"--policy {text}: not 'baseline', 'gains:...' or an existing "
                             "checkpoint file")
        with open(body, "rb") as f:
            proto = eval_pb2.Policy(checkpoint=f.read())
        name = name or os.path.splitext(os.path.basename(body))[0]
    proto.name = name
    return PolicySpec(name=name, text=text, proto=proto)
