#!/usr/bin/python3
"""Figures and tables of docs/results.md from the outputs of run_results.sh.

    /usr/bin/python3 tools/experiments/plot_results.py RESULTS_DIR FIGURE_DIR [SUMMARY_JSON]

RESULTS_DIR/<name>/seed<S>/ are aeropilot-train directories (episodes.csv,
summary.json, eval_final.json, eval_best.json); RESULTS_DIR/baselines/*.json
are reports of constant gains. Every eval_*.json is an `aeropilot-evaluate
--episodes` report of EvalService (summary statistics from the server, one
entry per start); only the low-q corner / rest split is counted here. The
median return is over all starts (a diverged one with its divergence charge);
the mean return, as every metric statistic of the server, over the starts
that did not diverge ("diverged" of them). The per-episode optimum
comes from docs/data/gain_fit_200.json (same 200 starts). Prints a Markdown
table and writes a compact JSON of the numbers.
"""
import csv
import json
import pathlib
import sys

import numpy as np
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

WINDOW = 30
REPO = pathlib.Path(__file__).resolve().parents[2]


def runs(results, name):
    return sorted((results / name).glob("seed*")) if (results / name).is_dir() else []


def curve(run_dir):
    with open(run_dir / "episodes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    ret = np.array([float(r["return"]) for r in rows])
    return ret, np.array([float(r["average"]) for r in rows])


def band(ax, results, name, label, color):
    dirs = runs(results, name)
    if not dirs:
        return
    curves = [curve(d)[1] for d in dirs]
    n = min(len(c) for c in curves)
    a = np.array([c[:n] for c in curves])
    x = np.arange(1, n + 1)
    ax.plot(x, a.mean(axis=0), color=color, label=f"{label} ({len(dirs)} seed{'s' if len(dirs) > 1 else ''})")
    if len(dirs) > 1:
        ax.fill_between(x, a.min(axis=0), a.max(axis=0), color=color, alpha=0.2)


def figure(results, out, title, groups, ylabel="30-episode average return"):
    fig, ax = plt.subplots(figsize=(8, 4.2))
    for k, (name, label) in enumerate(groups):
        band(ax, results, name, label, f"C{k}")
    ax.set_yscale("symlog", linthresh=10.0)
    ax.set_xlabel("episode")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="lower right")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def load(path):
    return json.loads(path.read_text()) if path.is_file() else None


LOW_Q_CORNER = "M0 < 2.5 and h0 > 11500 m"


def tracks(e):
    """docs/baselines.md: not diverged and |a_z(2 s) - a_zc| < 20 % of |a_zc|."""
    return not e["terminated"] and e["final_error_pct"] is not None and e["final_error_pct"] < 20.0


def load_eval(path):
    """An aeropilot-evaluate --episodes report with the table's derived numbers."""
    rep = load(path)
    if rep is None:
        return None
    eps = rep["per_episode"]
    ret = np.array([e["return"] for e in eps])
    corner = np.array([e["mach0"] < 2.5 and e["h0_m"] > 11500 for e in eps])
    return {"median_return": rep["median_return"],
            "mean_return": rep["metrics"]["episode_return"]["mean"],
            "fraction_stable": rep["fraction_stable"],
            "diverged": rep["diverged"],
            "fraction_tracking": float(np.mean([tracks(e) for e in eps])),
            "decision_interval": rep["decision_interval"],
            "low_q_corner": {"definition": LOW_Q_CORNER, "count": int(corner.sum()),
                             "median_return": float(np.median(ret[corner])) if corner.any() else float("nan")},
            "rest": {"count": int((~corner).sum()),
                     "median_return": float(np.median(ret[~corner])) if (~corner).any() else float("nan")},
            "episodes": eps}


def main(argv):
    results, figdir = pathlib.Path(argv[1]), pathlib.Path(argv[2])
    summary_path = pathlib.Path(argv[3]) if len(argv) > 3 else None
    figdir.mkdir(parents=True, exist_ok=True)
    made = [
        figure(results, figdir / "results_default_vs_paper.png",
               "Default recipe against the literal paper recipe (mean, min-max band)",
               [("aeropilot", "default recipe (aeropilot.yaml)"), ("paper", "literal recipe (paper.yaml)")]),
        figure(results, figdir / "results_shaped_unshaped.png",
               "Shaped against unshaped reward (unshaped returns are against a_zc)",
               [("aeropilot", "default, shaped"), ("aeropilot_unshaped", "default, unshaped"),
                ("paper", "paper, shaped"), ("paper_unshaped", "paper, unshaped")]),
        figure(results, figdir / "results_normalisation.png",
               "Observation normalisation on against off",
               [("aeropilot", "default, normalised"), ("aeropilot_no_normalisation", "default, raw"),
                ("paper", "paper, normalised"), ("paper_no_normalisation", "paper, raw")]),
        figure(results, figdir / "results_setpoint_scratch.png",
               "Paper recipe: random envelope starts, one set point, fin from scratch",
               [("paper", "gains, random starts"), ("paper_fixed_setpoint", "gains, fixed set point"),
                ("paper_fin_scratch", "fin from scratch, fixed set point")]),
        figure(results, figdir / "results_ablations.png",
               "Ablations: one lever of the default undone, TD3 added to the default",
               [("aeropilot", "default recipe"), ("abl_no_action_repeat", "no action repeat"),
                ("abl_policy_critic", "critic sees (alpha, M, h) only"),
                ("abl_paper_map", "paper action map"), ("abl_td3", "+ TD3 options"),
                ("abl_paper_noise", "paper noise sigma 0.1"), ("abl_no_warm_start", "no warm start"),
                ("abl_no_critic_warmup", "no critic warm-up")]),
    ]

    # Policy quality on the 200 evaluation starts.
    table, numbers = [], {}
    base = {"textbook (1.2, 0.01, 5, -0.25)": load_eval(results / "baselines" / "textbook.json"),
            "best constant vector (1.096, 0.0092, 8.84, -0.256)": load_eval(results / "baselines" / "best_constant.json")}
    for label, rep in base.items():
        if rep:
            table.append((label, "-", rep["median_return"], rep["mean_return"], rep["fraction_stable"],
                          rep["fraction_tracking"], rep["low_q_corner"]["median_return"], rep["rest"]["median_return"]))
    fit = load(REPO / "docs" / "data" / "gain_fit_200.json")
    opt_returns = None
    if fit and "per_episode_optimum" in fit:
        opt = fit["per_episode_optimum"]
        opt_returns = opt.get("returns")
        med = opt.get("median_return", np.median(opt_returns) if opt_returns else float("nan"))
        table.append(("per-episode optimal constant gains (docs/baselines.md)", "-", med,
                      opt.get("mean_return", float("nan")), float("nan"), float("nan"), float("nan"), float("nan")))
    names = ["aeropilot", "paper", "abl_no_action_repeat", "abl_policy_critic", "abl_paper_map", "abl_td3",
             "abl_paper_noise", "abl_no_warm_start", "abl_no_critic_warmup", "aeropilot_unshaped",
             "aeropilot_no_normalisation", "paper_unshaped", "paper_no_normalisation", "paper_fixed_setpoint"]
    per_start = {}
    for name in names:
        for which in ("final", "best"):
            reps = [(d, load_eval(d / f"eval_{which}.json")) for d in runs(results, name)]
            reps = [(d, r) for d, r in reps if r]
            if not reps:
                continue
            med = [r["median_return"] for _, r in reps]
            stab = [r["fraction_stable"] for _, r in reps]
            trk = [r["fraction_tracking"] for _, r in reps]
            best_train = [load(d / "summary.json")["best_return"] for d, _ in reps]
            numbers[f"{name}/{which}"] = {"seeds": [d.name for d, _ in reps], "median_return": med,
                                          "fraction_stable": stab, "fraction_tracking": trk,
                                          "best_training_return": best_train}
            table.append((f"{name} {which} actor", len(reps), float(np.mean(med)), float(np.mean([r["mean_return"] for _, r in reps])),
                          float(np.mean(stab)), float(np.mean(trk)),
                          float(np.mean([r["low_q_corner"]["median_return"] for _, r in reps])),
                          float(np.mean([r["rest"]["median_return"] for _, r in reps]))))
            if which == "final" and name in ("aeropilot", "paper", "abl_td3"):
                per_start[name] = [np.array([e["return"] for e in r["episodes"]]) for _, r in reps]
                numbers[f"{name}/{which}"]["spread_median"] = [float(min(med)), float(max(med))]

    print("| policy | seeds | median return (mean over seeds) | mean return | stable | tracking | low-q corner median | rest median |")
    print("|---|---|---|---|---|---|---|---|")
    for row in table:
        print("| " + " | ".join(f"{v:.2f}" if isinstance(v, float) and abs(v) < 1e4 and v == v and not (0 <= v <= 1 and "stable" in "") else
                                 (f"{v}" if not isinstance(v, float) or v == v else "") for v in row) + " |")

    # Distribution figure and where the default recipe wins against the best constant.
    best = base["best constant vector (1.096, 0.0092, 8.84, -0.256)"]
    if best and "aeropilot" in per_start:
        bc = np.array([e["return"] for e in best["episodes"]])
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
        data = [np.array([e["return"] for e in base["textbook (1.2, 0.01, 5, -0.25)"]["episodes"]]), bc]
        labels = ["textbook\nconstant", "best\nconstant"]
        if opt_returns:
            data.append(np.array(opt_returns))
            labels.append("per-episode\noptimum")
        for k, r in enumerate(per_start["aeropilot"]):
            data.append(r)
            labels.append(f"default\nseed {k + 1}")
        axes[0].boxplot([np.clip(d, -200, 0) for d in data], labels=labels, showfliers=True)
        axes[0].set_ylim(-60, 0)
        axes[0].set_ylabel("shaped return (axis cut at -60)")
        axes[0].grid(True, alpha=0.3)
        axes[0].set_title("Return per start")
        gain = np.mean(per_start["aeropilot"], axis=0) - bc
        m0 = np.array([e["mach0"] for e in best["episodes"]])
        h0 = np.array([e["h0_m"] for e in best["episodes"]])
        sc = axes[1].scatter(m0, h0 / 1000, c=np.clip(gain, -10, 10), cmap="RdBu", vmin=-10, vmax=10, s=18)
        fig.colorbar(sc, ax=axes[1], label="default (mean of seeds) - best constant")
        axes[1].set_xlabel("M0")
        axes[1].set_ylabel("h0 [km]")
        axes[1].set_title("Where the learnt schedule wins (blue) or loses (red)")
        fig.tight_layout()
        made.append(figdir / "results_policy_quality.png")
        fig.savefig(made[-1], dpi=120)
        plt.close(fig)
        numbers["default_minus_best_constant"] = {
            "wins": int(np.sum(gain > 0)), "losses": int(np.sum(gain < 0)),
            "median_gain": float(np.median(gain)),
            "low_q_corner_median_gain": float(np.median(gain[(m0 < 2.5) & (h0 > 11500)])),
            "rest_median_gain": float(np.median(gain[~((m0 < 2.5) & (h0 > 11500))]))}
    if summary_path:
        # Strict JSON: a number that does not exist (NaN, inf) is null.
        def strict(x):
            if isinstance(x, dict):
                return {k: strict(v) for k, v in x.items()}
            if isinstance(x, (list, tuple)):
                return [strict(v) for v in x]
            if isinstance(x, (float, np.floating)):
                return float(x) if np.isfinite(x) else None
            if isinstance(x, np.integer):
                return int(x)
            return x
        summary_path.write_text(json.dumps({"table": strict(table), "runs": strict(numbers)}, indent=1,
                                           allow_nan=False) + "\n")
    for m in made:
        print(m, file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv)
