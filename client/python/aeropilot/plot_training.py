"""Learning curves of aeropilot-train runs, as PNG.

    python -m aeropilot.plot_training runs/paper_s1 runs/aero_s1 --out curves.png

Each DIR is an aeropilot-train output directory: its episodes.csv (columns
episode, return, average, steps, wall_s, sigma, diverged, seed, alpha0_deg,
mach0, h0_m, mean_<action> ...) gives one curve per run; summary.json, when
present, names the config and seed in the legend. The top panel shows every
episode's return (dots) and its moving average over --window episodes (line),
the panels below the moving average of each per-episode mean action.
Output: --out, else DIR/learning_curve.png for one DIR, else
./learning_curves.png.
"""
import argparse
import csv
import json
import pathlib
import sys

import numpy as np

_REQUIRED = ("episode", "return")


class RunError(ValueError):
    """A training directory that cannot be plotted; the message names the file."""


def read_run(directory):
    """{"label", "columns": {name: array}, "actions": [names]} of one run."""
    directory = pathlib.Path(directory)
    path = directory / "episodes.csv"
    if not path.is_file():
        raise RunError(f"{path}: not found (is {directory} an aeropilot-train output directory?)")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise RunError(f"{path}: no episodes yet")
    missing = [c for c in _REQUIRED if c not in rows[0]]
    if missing:
        raise RunError(f"{path}: missing column(s) {', '.join(missing)}")
    columns = {}
    for name in rows[0]:
        try:
            columns[name] = np.array([float(r[name]) for r in rows])
        except (TypeError, ValueError):
            if name in _REQUIRED:
                raise RunError(f"{path}: column {name!r} is not numeric") from None
    label = directory.name
    summary_path = directory / "summary.json"
    if summary_path.is_file():
        try:
            summary = json.loads(summary_path.read_text())
            label = f"{directory.name} ({summary.get('config', '?')}, seed {summary.get('seed', '?')})"
        except json.JSONDecodeError:
            pass  # a run still being written; the CSV is what matters
    actions = [name[len("mean_"):] for name in columns if name.startswith("mean_")]
    return {"label": label, "columns": columns, "actions": actions}


def moving_average(values, window):
    """Trailing mean over up to `window` values (shorter at the start)."""
    cumsum = np.cumsum(np.insert(values, 0, 0.0))
    n = np.arange(1, len(values) + 1)
    start = np.maximum(n - window, 0)
    return (cumsum[n] - cumsum[start]) / (n - start)


def plot(runs, out, window=50, yscale="symlog", title=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    actions = []
    for run in runs:
        actions += [a for a in run["actions"] if a not in actions]
    fig, axes = plt.subplots(1 + len(actions), 1, sharex=True,
                             figsize=(8, 3.2 + 1.6 * len(actions)),
                             gridspec_kw={"height_ratios": [2.5] + [1] * len(actions)},
                             squeeze=False)
    axes = axes[:, 0]
    for k, run in enumerate(runs):
        color = f"C{k % 10}"
        episode, ret = run["columns"]["episode"], run["columns"]["return"]
        axes[0].plot(episode, ret, ".", color=color, alpha=0.25, markersize=2)
        axes[0].plot(episode, moving_average(ret, window), "-", color=color, label=run["label"])
        for ax, name in zip(axes[1:], actions):
            values = run["columns"].get(f"mean_{name}")
            if values is not None:
                ax.plot(episode, moving_average(values, window), "-", color=color)
    axes[0].set_ylabel("episode return")
    if yscale == "symlog":
        axes[0].set_yscale("symlog", linthresh=10.0)
    axes[0].grid(True, alpha=0.3)
    axes[0].legend(loc="lower right", fontsize="small")
    axes[0].set_title(title or f"Learning curves (lines: moving average over {window} episodes)")
    for ax, name in zip(axes[1:], actions):
        ax.set_ylabel(f"mean {name}")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("episode")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m aeropilot.plot_training",
                                description=__doc__.split("\n")[0])
    p.add_argument("dirs", nargs="+", metavar="DIR", help="aeropilot-train output directories")
    p.add_argument("--out", type=pathlib.Path, help="PNG path")
    p.add_argument("--window", type=int, default=50, help="moving-average window [episodes]")
    p.add_argument("--yscale", choices=["symlog", "linear"], default="symlog")
    p.add_argument("--title")
    args = p.parse_args(argv)
    if args.window < 1:
        p.error("--window must be at least 1")
    try:
        runs = [read_run(d) for d in args.dirs]
    except RunError as error:
        print(f"plot_training: {error}", file=sys.stderr)
        return 2
    out = args.out or (pathlib.Path(args.dirs[0]) / "learning_curve.png" if len(args.dirs) == 1
                       else pathlib.Path("learning_curves.png"))
    plot(runs, out, args.window, args.yscale, args.title)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
