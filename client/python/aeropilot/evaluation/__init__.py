"""Evaluation reports: the ``aeropilot-eval`` command line and its parts.

``python -m aeropilot.evaluation --target HOST:PORT --policy baseline
--policy gains:1.2,0.01,5,-0.25 --policy runs/best_actor.apck --out DIR``
asks an aeropilot-eval-server for Evaluate, Robustness and Margins of every
policy and writes DIR/report.json, DIR/summary.md and PNG figures (see
docs/eval.md). ``policy_spec`` parses a --policy value, ``EvalClient`` wraps
the three streaming RPCs, ``report`` and ``figures`` write the outputs.
"""
from aeropilot.evaluation.policy_spec import PolicySpec, parse_policy
from aeropilot.evaluation.client import EvalClient, EvalError

__all__ = ["EvalClient", "EvalError", "PolicySpec", "parse_policy"]
