"""The per-episode bound on a subset of the held-out starts, beside every certified policy there.

    bound_subset.py CERTIFICATION_DIR OUT_JSON GAIN_FIT_JSON...

GAIN_FIT_JSON: aeropilot-gain-fit reports over consecutive blocks of the held-out starts (env
seeds 2000000..; each block's "seed" and "count"); together they must be one run of seeds. The
policies' returns on the same starts come from CERTIFICATION_DIR/<policy>.json ("heldout":
"returns" in seed order from "first_seed", the evaluator's divergence rule). Writes OUT_JSON
(strict JSON) and prints a markdown table: median over the subset per policy; learnt rows also
the median, min and max over the 5 seeds of each actor's median.
"""
import json
import pathlib
import statistics
import sys


def main(argv):
    certification, out = pathlib.Path(argv[1]), pathlib.Path(argv[2])
    blocks = sorted((json.load(open(p)) for p in argv[3:]), key=lambda b: b["seed"])
    first, bound = blocks[0]["seed"], []
    for b in blocks:
        if b["seed"] != first + len(bound):
            sys.exit(f"gain-fit blocks are not consecutive at seed {b['seed']}")
        bound += b["per_episode_optimum"]["returns"]
    n = len(bound)
    rows = {"per-episode optimal constant gains": statistics.median(bound)}
    per_seed = {}
    for path in sorted(certification.glob("*.json")):
        c = json.loads(path.read_text())
        if "heldout" not in c:
            continue
        h = c["heldout"]
        offset = first - h["first_seed"]
        if offset < 0 or offset + n > len(h["returns"]):
            sys.exit(f"{path}: its held-out returns do not cover seeds {first}..{first + n - 1}")
        m = statistics.median(h["returns"][offset:offset + n])
        rows[c["policy"]] = m
        for kind in ("final", "best"):
            if c["policy"].startswith("aeropilot_seed") and c["policy"].endswith("_" + kind):
                per_seed.setdefault(kind, []).append(m)
    summary = {"first_seed": first, "count": n, "median_return": rows,
               "default_recipe": {k: {"median": statistics.median(v), "min": min(v),
                                      "max": max(v), "per_seed": v} for k, v in per_seed.items()},
               "bound_beaten_by_final_actors": sum(v > rows["per-episode optimal constant gains"]
                                                   for v in per_seed.get("final", []))}
    out.write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    print(f"held-out starts {first}..{first + n - 1} ({n})")
    for name in ("per-episode optimal constant gains", "baseline", "textbook", "best_constant"):
        print(f"| {name} | {rows[name]:.2f} |")
    for kind, v in summary["default_recipe"].items():
        print(f"| default recipe, {kind} actor, 5 seeds | {v['median']:.2f} ({v['min']:.2f}..{v['max']:.2f}) |")


if __name__ == "__main__":
    main(sys.argv)
