"""Writes the actor's pre-training table (network.pretrain_table, trainer/gain_table.h).

    gain_table.py GAIN_FIT_JSON STARTS_JSON OUT_CSV [--alpha-grid DEG,DEG,...]
                  [--fin-limit ROWS_JSON RAD] [--shrink LAMBDA] [--in-sample]

GAIN_FIT_JSON: aeropilot-gain-fit's report (its per_episode_optimum.gains, start i = env seed
seed + i); STARTS_JSON: aeropilot-evaluate --episodes over the same starts (any policy: only
each episode's start, alpha0_deg, mach0, h0_m, is read, matched by seed). The starts must not be
the evaluation or held-out ones (env seeds 1000000.. and 2000000..): the table is training data.
--alpha-grid: each start's row is written once per angle of attack of the grid instead of at its
alpha0: the gains are constant over the episode, whose alpha sweeps far from alpha0 (to trim for
the command, beyond 20 deg in the low-dynamic-pressure corner), so the actor is taught the same
gains at every alpha it will see, i.e. a schedule in (M, h).
--fin-limit: rows whose optimum, flown at its own start (row_stability.py's ROWS_JSON), swings
the fin beyond RAD get the report's best single vector instead (the per-episode optimum ignores
the fin: in the low-dynamic-pressure corner it buys return with fin beyond 90 deg, which the
evaluator's verdict calls unstable, and an actor fitted to it overshoots there).
--shrink: each row's gains moved toward the report's best single vector, log|g| = log|g_best| +
LAMBDA (log|g_row| - log|g_best|) (a straight line in the sign-aware log map's u; 1 = the row,
0 = the best vector), for a table smoother across starts than the per-episode optima.
--in-sample: a diagnostic, never a recipe: allows the evaluation starts (env seeds 1000000..),
so that an actor fitted to the very optima of the starts it is scored on shows how far the
per-episode optimum is from a schedule in (alpha, M, h). The held-out starts stay refused.
"""
import csv
import json
import math
import sys


def main(argv):
    grid = None
    if "--alpha-grid" in argv:
        k = argv.index("--alpha-grid")
        grid = [float(a) for a in argv[k + 1].split(",")]
        argv = argv[:k] + argv[k + 2:]
    fin_limit = None
    if "--fin-limit" in argv:
        k = argv.index("--fin-limit")
        fin_limit = (json.load(open(argv[k + 1])), float(argv[k + 2]))
        argv = argv[:k] + argv[k + 3:]
    shrink = None
    if "--shrink" in argv:
        k = argv.index("--shrink")
        shrink = float(argv[k + 1])
        argv = argv[:k] + argv[k + 2:]
    in_sample = "--in-sample" in argv
    argv = [a for a in argv if a != "--in-sample"]
    fit = json.load(open(argv[1]))
    starts = {e["seed"]: e for e in json.load(open(argv[2]))["per_episode"]}
    seed0 = fit["seed"]
    refused = (2000000, 3000000) if in_sample else (1000000, 3000000)
    if refused[0] <= seed0 < refused[1] or refused[0] <= seed0 + fit["count"] - 1 < refused[1]:
        sys.exit(f"{argv[1]}: env seeds {seed0}.. overlap the "
                 + ("held-out" if in_sample else "evaluation or held-out") + " starts")
    best = fit["best_constant"]["gains"]
    with open(argv[3], "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["alpha0_deg", "mach0", "h0_m", "K_DC", "K_A", "K_I", "K_g"])
        for i, gains in enumerate(fit["per_episode_optimum"]["gains"]):
            s = starts[seed0 + i]
            if fin_limit:
                row = fin_limit[0][i]
                assert row["seed"] == seed0 + i
                if row["peak_abs_delta_rad"] > fin_limit[1]:
                    gains = best
            if shrink is not None:
                gains = [math.copysign(math.exp(math.log(abs(b)) + shrink * (math.log(abs(g)) - math.log(abs(b)))), b)
                         for g, b in zip(gains, best)]
            for alpha in grid or [s["alpha0_deg"]]:
                w.writerow([repr(alpha), repr(s["mach0"]), repr(s["h0_m"])] + [repr(g) for g in gains])


if __name__ == "__main__":
    main(sys.argv)
