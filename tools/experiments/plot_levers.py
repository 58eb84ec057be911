"""Draws the levers toward the per-episode bound (docs/results.md "Toward the bound").

    plot_levers.py LEVERS_SUMMARY_JSON OUT_PNG [--bound R200,RHELDOUT] [--best-constant R200,RHELDOUT]

LEVERS_SUMMARY_JSON: summarise_levers.py's rows (median over seeds with min..max). One panel per
start set: each lever's median shaped return with its seeds' range, filled when every seed is at
least 98.5 % stable on that set (issue 11, item 6), hollow otherwise, sorted by the 200 starts'
median; vertical lines at the default recipe, the best constant vector and the per-episode bound.
The x axis stops at -20, where a collapsed seed's range is cut (its arrow marks it).
"""
import argparse
import json
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MIN_STABLE = 0.985
LEFT = -20.0


def pair(text):
    a, b = (float(x) for x in text.split(","))
    return a, b


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("summary", type=pathlib.Path)
    p.add_argument("out", type=pathlib.Path)
    p.add_argument("--bound", type=pair, default=(-10.788470689515155, -11.66553821909947))
    p.add_argument("--best-constant", type=pair, default=(-15.003451889305719, -16.286586042630557))
    args = p.parse_args()
    rows = json.loads(args.summary.read_text())
    default = next(r for r in rows if r["name"] == "default recipe")
    rows.sort(key=lambda r: r["return_200"]["median"])
    fig, axes = plt.subplots(1, 2, figsize=(11, 0.32 * len(rows) + 1.6), sharey=True)
    for k, (ax, key, stable, title) in enumerate(zip(
            axes, ("return_200", "return_heldout"), ("stable_200", "stable_heldout"),
            ("200 evaluation starts", "1000 held-out starts"))):
        for y, r in enumerate(rows):
            s = r[key]
            ok = r[stable]["min"] >= MIN_STABLE
            lo = max(s["min"], LEFT)
            color = "tab:green" if r["name"].startswith("distill") else (
                "black" if r["name"] == "default recipe" else "tab:blue")
            ax.plot([lo, s["max"]], [y, y], color=color, lw=1.5)
            if s["min"] < LEFT:
                ax.annotate("", xy=(LEFT, y), xytext=(LEFT + 0.6, y),
                            arrowprops=dict(arrowstyle="->", color=color, lw=1.0))
            ax.plot([s["median"]], [y], "o", color=color, mfc=color if ok else "white", ms=6)
        for x, label, style in ((default[key]["median"], "default recipe", "-"),
                                (args.best_constant[k], "best constant vector", "--"),
                                (args.bound[k], "per-episode bound", ":")):
            ax.axvline(x, color="grey", ls=style, lw=1, label=label)
        ax.set_xlim(LEFT, -10.0)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("median shaped return of the final actor (seeds: median, range)")
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(range(len(rows)), [r["name"] for r in rows], fontsize=8)
    axes[1].legend(fontsize=7, loc="lower left")
    fig.suptitle("Levers toward the per-episode bound, 5 seeds each; filled: every seed >= 98.5 % "
                 "stable on that set; green: distillation", fontsize=9)
    fig.tight_layout()
    fig.savefig(args.out, dpi=90)


if __name__ == "__main__":
    main()
