"""Writes a pre-training table (network.pretrain_table, trainer/gain_table.h) that distils
several trained actors into one: the ensemble's mean gains over the envelope.

    PYTHONPATH=client/python .venv/bin/python tools/experiments/distill_table.py \
        OUT_CSV ACTOR.apck... [--count N] [--seed S] [--certified CERTIFICATION_DIR]

(the client of this tree: it needs aeropilot.Policy.unsquash). The committed table
docs/data/runs/levers/distill_table.csv is
    distill_table.py docs/data/runs/levers/distill_table.csv \
        docs/data/runs/aeropilot/seed{1,2,3,4,5}/final_actor.apck

Observations (alpha, M, h) are drawn uniformly over SPEC's envelope, alpha in [-20, 20] deg,
M in [2, 4], h in [6000, 14000] m (numpy's default_rng(S), default N = 1000, S = 20261217; one
row per draw). At each, every actor's normalised action u (its tanh output, aeropilot.Policy's
``squashed``) is taken and the mean over actors mapped back to gains by the first actor's action
map (``unsquash``): the average is taken in u, where the trainer's fit works and where a
log-mapped gain is averaged geometrically. The actors must share that map and the gains mode.
--certified: only the actors that certify.py's verdict in CERTIFICATION_DIR certified (margins
at 6/8/10 km and +-40 % at the paper's scenario; the file aeropilot_seed<S>_final.json for an actor
at .../seed<S>/final_actor.apck) are distilled; the others are named and left out.
Only the table's start columns are an observation: the trainer normalises them as the actor
sees them, so alpha0_deg is the observation's alpha in degrees.
"""
import argparse
import csv
import json
import math
import pathlib

import numpy as np

from aeropilot import Policy

ALPHA_DEG = (-20.0, 20.0)  # SPEC.md, "Initial state": the envelope
MACH = (2.0, 4.0)
H_M = (6000.0, 14000.0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out_csv")
    parser.add_argument("actors", nargs="+")
    parser.add_argument("--count", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=20261217)
    parser.add_argument("--certified", type=pathlib.Path)
    args = parser.parse_args()
    if args.certified:
        kept = []
        for path in args.actors:
            record = args.certified / f"aeropilot_{pathlib.Path(path).parent.name}_final.json"
            if not record.exists():
                raise SystemExit(f"{path}: no certification {record}")
            if json.loads(record.read_text())["verdict"]["certified"]:
                kept.append(path)
            else:
                print(f"{path}: not certified ({record}), left out")
        if not kept:
            raise SystemExit("no certified actor to distil")
        args.actors = kept

    policies = [Policy.load(path) for path in args.actors]
    first = policies[0]
    for path, p in zip(args.actors, policies):
        if p.action_mode != "gains" or p.layers[0] != 3:
            raise SystemExit(f"{path}: not a gains-mode actor of (alpha, M, h)")
        if p.action_names != first.action_names or \
                not np.allclose(p.unsquash(np.zeros((1, p.action_size))),
                                first.unsquash(np.zeros((1, p.action_size)))):
            raise SystemExit(f"{path}: another action map than {args.actors[0]}'s")

    rng = np.random.default_rng(args.seed)
    alpha_deg = rng.uniform(*ALPHA_DEG, args.count)
    mach = rng.uniform(*MACH, args.count)
    h = rng.uniform(*H_M, args.count)
    obs = np.column_stack([np.radians(alpha_deg), mach, h])
    u = np.mean([p.squashed(obs).astype(np.float64) for p in policies], axis=0)
    gains = first.unsquash(u)

    with open(args.out_csv, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["alpha0_deg", "mach0", "h0_m", *first.action_names])
        for i in range(args.count):
            w.writerow([repr(float(alpha_deg[i])), repr(float(mach[i])), repr(float(h[i]))] +
                       [repr(float(g)) for g in gains[i]])
    spread = np.std([p.squashed(obs).astype(np.float64) for p in policies], axis=0).mean(axis=0)
    print(f"{args.out_csv}: {args.count} rows from {len(policies)} actors; "
          f"mean spread of u across actors per action: {np.round(spread, 3).tolist()}")
    assert all(math.isfinite(g) for g in gains.ravel())


if __name__ == "__main__":
    main()
