#!/usr/bin/python3
"""Copies the small outputs of run_results.sh runs into the repository's run folders.

    .venv/bin/python tools/experiments/slim_runs.py RESULTS_DIR DEST_DIR NAME... [--actor NAME/seedS]

For every RESULTS_DIR/NAME/seed<S>/ it writes DEST_DIR/NAME/seed<S>/ with
command.txt, config.yaml and summary.json as the run wrote them; episodes.csv
gzipped (episodes.csv.gz, the learning curves); eval_final.json and
eval_best.json without their per-episode lists; and the final actor's
per-episode list cut to the fields the tables of docs/results.md read
(eval_final_episodes.json.gz: the start, return, terminated, stable,
final_error_pct, peak_abs_delta_rad). No checkpoint is copied except the
final actors named by --actor (NAME/seedS). gzip is written with mtime 0, so
copying the same run twice gives the same bytes.
"""
import argparse
import gzip
import json
import pathlib
import shutil

PLAIN = ("command.txt", "config.yaml", "summary.json")
EPISODE_FIELDS = ("seed", "alpha0_deg", "mach0", "h0_m", "return", "terminated", "stable",
                  "final_error_pct", "peak_abs_delta_rad")


def write_gzip(path, data):
    with open(path, "wb") as raw, gzip.GzipFile(fileobj=raw, mode="wb", compresslevel=9, mtime=0,
                                                filename="") as f:
        f.write(data)


def slim_eval(src, dest, episodes_dest):
    report = json.loads(src.read_text())
    episodes = report.pop("per_episode", None)
    dest.write_text(json.dumps(report, indent=1, sort_keys=True, allow_nan=False) + "\n")
    if episodes_dest is not None and episodes is not None:
        cut = [{k: e[k] for k in EPISODE_FIELDS} for e in episodes]
        write_gzip(episodes_dest, (json.dumps(cut, allow_nan=False) + "\n").encode())


def slim_run(src, dest, keep_actor):
    dest.mkdir(parents=True, exist_ok=True)
    for name in PLAIN:
        shutil.copyfile(src / name, dest / name)
    write_gzip(dest / "episodes.csv.gz", (src / "episodes.csv").read_bytes())
    for which in ("final", "best"):
        report = src / f"eval_{which}.json"
        if report.is_file():  # fin-mode runs are not evaluated
            slim_eval(report, dest / f"eval_{which}.json",
                      dest / "eval_final_episodes.json.gz" if which == "final" else None)
    if keep_actor:
        shutil.copyfile(src / "final_actor.apck", dest / "final_actor.apck")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", type=pathlib.Path)
    ap.add_argument("dest", type=pathlib.Path)
    ap.add_argument("names", nargs="+")
    ap.add_argument("--actor", action="append", default=[], help="NAME/seedS whose final actor is kept")
    args = ap.parse_args()
    for name in args.names:
        seeds = sorted((args.results / name).glob("seed*"))
        if not seeds:
            raise SystemExit(f"{args.results / name}: no seed folders")
        for src in seeds:
            if not (src / "summary.json").is_file():
                print(f"skipped {src}: no summary.json (run not finished)")
                continue
            slim_run(src, args.dest / name / src.name, f"{name}/{src.name}" in args.actor)
            print(f"{src} -> {args.dest / name / src.name}")


if __name__ == "__main__":
    main()
