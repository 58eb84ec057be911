"""Flies each per-episode optimum of an aeropilot-gain-fit report at its own start.

    row_stability.py BIN_DIR EVAL_ADDRESS GAIN_FIT_JSON OUT_JSON

Through the eval service (aeropilot-evaluate, the trainer's divergence rule), start i = env seed
seed + i with its optimal gains; writes per row the seed, the evaluator's stable verdict, the
return and the peak |fin| (rad), which gain_table.py --fin-limit reads.
"""
import json
import subprocess
import sys


def main(argv):
    bin_dir, address, fit_path, out_path = argv[1:5]
    fit = json.load(open(fit_path))
    rows = []
    for i, gains in enumerate(fit["per_episode_optimum"]["gains"]):
        seed = fit["seed"] + i
        r = subprocess.run([f"{bin_dir}/aeropilot-evaluate", "--address", address, "--gains",
                            ",".join(repr(g) for g in gains), "--count", "1", "--seed", str(seed),
                            "--episodes"], capture_output=True, text=True, check=True)
        e = json.loads(r.stdout)["per_episode"][0]
        rows.append({"seed": seed, "stable": e["stable"], "return": e["return"],
                     "peak_abs_delta_rad": e["peak_abs_delta_rad"]})
    json.dump(rows, open(out_path, "w"), indent=1, allow_nan=False)
    print(f"{sum(not r['stable'] for r in rows)} of {len(rows)} rows unstable")


if __name__ == "__main__":
    main(sys.argv)
