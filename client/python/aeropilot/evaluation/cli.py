"""aeropilot-eval: compare policies by Evaluate, Robustness and Margins in one report."""
import argparse
import json
import os
import re
import sys

from aeropilot.evaluation import figures, report
from aeropilot.evaluation.client import EvalClient, EvalError
from aeropilot.evaluation.policy_spec import parse_policy


def _parser():
    p = argparse.ArgumentParser(
        prog="aeropilot-eval",
        description="Evaluate policies on an aeropilot-eval-server and write report.json, "
                    "summary.md and PNG figures into --out.")
    p.add_argument("--target", required=True, help="HOST:PORT of aeropilot-eval-server")
    p.add_argument("--policy", action="append", required=True,
                   help="baseline | gains:K_DC,K_A,K_I,K_g | PATH of a checkpoint; "
                        "NAME=... labels it; repeat to compare")
    p.add_argument("--out", required=True, help="output directory (created)")
    p.add_argument("--count", type=int, default=200, help="Evaluate: envelope starts")
    p.add_argument("--seed", type=int, default=0, help="seed of the starts and samples")
    p.add_argument("--samples", type=int, default=200, help="Robustness: Monte Carlo samples")
    p.add_argument("--uncertainty", type=float, default=0.4,
                   help="Robustness: each coefficient scaled by U[1-u, 1+u]")
    p.add_argument("--heights", type=float, nargs="+", default=[6000.0, 8000.0, 10000.0],
                   help="Margins: heights [m]")
    p.add_argument("--figure-scenarios", type=int, default=3,
                   help="random scenarios in the response figure")
    p.add_argument("--bundle-samples", type=int, default=40,
                   help="samples drawn in the uncertainty bundle figure")
    p.add_argument("--decision-interval", type=int, default=None,
                   help="control steps each decision is held, for every policy "
                        "(default: each policy's own; a checkpoint records it)")
    p.add_argument("--timeout", type=float, default=600.0, help="deadline of each call [s]")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return p


def _file_name(name):
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "policy"


def main(argv=None):
    args = _parser().parse_args(argv)
    for flag, value in (("--count", args.count), ("--samples", args.samples),
                        ("--decision-interval",
                         1 if args.decision_interval is None else args.decision_interval)):
        if value < 1:
            print(f"aeropilot-eval: {flag}: must be at least 1", file=sys.stderr)
            return 2
    try:
        specs = [parse_policy(t) for t in args.policy]
    except ValueError as e:
        print(f"aeropilot-eval: {e}", file=sys.stderr)
        return 2
    if args.decision_interval is not None:
        for s in specs:
            s.proto.decision_interval = args.decision_interval
    seen = {}
    for s in specs:  # unique labels
        n = seen.get(s.name, 0)
        seen[s.name] = n + 1
        if n:
            s.name = f"{s.name}#{n + 1}"
            s.proto.name = s.name
    os.makedirs(args.out, exist_ok=True)
    client = EvalClient(args.target, timeout_s=args.timeout, progress=not args.quiet)
    out = {"target": args.target, "generated_by": "aeropilot-eval",
           "settings": {"count": args.count, "seed": args.seed, "samples": args.samples,
                        "uncertainty": args.uncertainty, "heights_m": args.heights,
                        "decision_interval": args.decision_interval},
           "policies": {}}
    shown, fig_list = {}, []
    try:
        for s in specs:
            ev = client.evaluate(s.proto, count=args.count, seed=args.seed)
            rb = client.robustness(s.proto, samples=args.samples, uncertainty=args.uncertainty,
                                   seed=args.seed)
            mg = client.margins(s.proto, heights_m=args.heights)
            entry = {"spec": s.text, "decision_interval": ev.decision_interval,
                     "evaluate": dict(report.summary_dict(ev.summary),
                                      decision_interval=ev.decision_interval,
                                      default_alpha_limit_deg=ev.default_alpha_limit_deg),
                     "robustness": dict(report.summary_dict(rb.summary),
                                        uncertainty=rb.uncertainty,
                                        decision_interval=rb.decision_interval,
                                        default_alpha_limit_deg=rb.default_alpha_limit_deg),
                     "margins": report.margins_list(mg),
                     "margins_decision_interval": mg.decision_interval}
            out["policies"][s.name] = entry
            # Figures: the same few scenarios for every policy, a bundle, margins.
            shown[s.name] = client.evaluate(s.proto, count=args.figure_scenarios,
                                            seed=args.seed, include_trajectories=True)
            bundle = client.robustness(s.proto, samples=args.bundle_samples,
                                       uncertainty=args.uncertainty, seed=args.seed,
                                       include_trajectories=True)
            base = _file_name(s.name)
            figures.uncertainty_bundle(os.path.join(args.out, f"uncertainty_{base}.png"),
                                       s.name, bundle)
            figures.margin_responses(os.path.join(args.out, f"margins_{base}.png"), s.name, mg)
            fig_list += [(f"Uncertainty bundle: {s.name}", f"uncertainty_{base}.png"),
                         (f"Margin responses: {s.name}", f"margins_{base}.png")]
    except EvalError as e:
        print(f"aeropilot-eval: {e}", file=sys.stderr)
        return 1
    finally:
        client.close()
    figures.responses(os.path.join(args.out, "responses.png"), shown)
    figures.metric_table(os.path.join(args.out, "metrics_table.png"), out, report.METRICS)
    fig_list = [("Responses (a_z, alpha, Mach, fin angle)", "responses.png"),
                ("Policy x metric table", "metrics_table.png")] + fig_list
    out["figures"] = [f for _, f in fig_list]
    report.write_json(os.path.join(args.out, "report.json"), out)
    with open(os.path.join(args.out, "summary.md"), "w") as f:
        f.write(report.markdown(out, fig_list))
    with open(os.path.join(args.out, "command.json"), "w") as f:
        json.dump({"argv": ["aeropilot-eval", *(sys.argv[1:] if argv is None else argv)]}, f)
        f.write("\n")
    if not args.quiet:
        print(f"wrote {os.path.join(args.out, 'report.json')}", file=sys.stderr)
    return 0
