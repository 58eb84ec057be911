"""Summarises the levers group of run_results.sh against the default recipe.

    summarise_levers.py LEVERS_DIR CERTIFICATION_DIR OUT_JSON

LEVERS_DIR holds lever_<name>/seed<S>/{summary.json,eval_final.json,eval_final_heldout.json}
(run_results.sh ... levers); the default recipe's row comes from CERTIFICATION_DIR's
aeropilot_seed<S>_final.json (its "evaluate" and "heldout" parts: the same evaluator, starts
and divergence rule). Writes OUT_JSON (strict JSON: per seed and the median with min..max over
the seeds) and prints the markdown table of docs/results.md ("Toward the bound").
"""
import json
import math
import pathlib
import statistics
import sys


def spread(values):
    return {"median": statistics.median(values), "min": min(values), "max": max(values),
            "per_seed": values}


def row(name, seeds):
    """seeds: list of dicts with return_200, return_heldout, stable_200, stable_heldout, wall_s."""
    out = {"name": name, "seeds": len(seeds)}
    for key in ("return_200", "return_heldout", "stable_200", "stable_heldout", "wall_s"):
        values = [s[key] for s in seeds if s.get(key) is not None]
        out[key] = spread(values) if values else None
    return out


def lever_seeds(directory):
    seeds = []
    for seed_dir in sorted(directory.glob("seed*"), key=lambda p: int(p.name[4:])):
        run = json.loads((seed_dir / "summary.json").read_text())
        e200 = json.loads((seed_dir / "eval_final.json").read_text())
        held = json.loads((seed_dir / "eval_final_heldout.json").read_text())
        seeds.append({"seed": int(seed_dir.name[4:]), "return_200": e200["median_return"],
                      "return_heldout": held["median_return"],
                      "stable_200": e200["fraction_stable"],
                      "stable_heldout": held["fraction_stable"], "wall_s": run["wall_s"]})
    return seeds


def default_seeds(certification, runs):
    seeds = []
    for path in sorted(certification.glob("aeropilot_seed*_final.json")):
        c = json.loads(path.read_text())
        seed = int(path.name[len("aeropilot_seed"):].split("_")[0])
        run = json.loads((runs / f"seed{seed}" / "summary.json").read_text())
        seeds.append({"seed": seed, "return_200": c["evaluate"]["median_return"],
                      "return_heldout": c["heldout"]["median_return"],
                      "stable_200": c["evaluate"]["fraction_stable"],
                      "stable_heldout": c["heldout"]["fraction_stable"],
                      "wall_s": run["wall_s"]})
    return seeds


def cell(s, fmt="{:.2f}", scale=1.0):
    if s is None:
        return ""
    return (fmt.format(s["median"] * scale) + " (" + fmt.format(s["min"] * scale) + ".." +
            fmt.format(s["max"] * scale) + ")")


def main(argv):
    levers, certification, out = (pathlib.Path(a) for a in argv[1:4])
    rows = [row("default recipe", default_seeds(certification,
                                                certification.parent / "aeropilot"))]
    for d in sorted(levers.glob("lever_*")):
        rows.append(row(d.name[len("lever_"):], lever_seeds(d)))
    out.write_text(json.dumps(rows, indent=2, allow_nan=False) + "\n")
    print("| recipe | seeds | median shaped return, 200 starts | held-out 1000 | stable % 200 "
          "| stable % held-out | wall s |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['name']} | {r['seeds']} | {cell(r['return_200'])} | "
              f"{cell(r['return_heldout'])} | {cell(r['stable_200'], '{:.1f}', 100)} | "
              f"{cell(r['stable_heldout'], '{:.1f}', 100)} | {cell(r['wall_s'], '{:.0f}')} |")


if __name__ == "__main__":
    main(sys.argv)
