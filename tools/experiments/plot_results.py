#!/usr/bin/python3
"""Figures and numbers of docs/results.md from run folders.

    .venv/bin/python tools/experiments/plot_results.py RESULTS_DIR FIGURE_DIR [SUMMARY_JSON]

RESULTS_DIR is what run_results.sh writes, or the committed docs/data/runs
(tools/experiments/slim_runs.py's copies). RESULTS_DIR/<name>/seed<S>/ holds a
training run: summary.json, episodes.csv or episodes.csv.gz (learning curves),
eval_final.json and eval_best.json (`aeropilot-evaluate` reports of
EvalService on the project's 200 evaluation starts: the server's median
return over all starts, a diverged one with its divergence charge; its
`fraction_stable`, the episode verdict; its `diverged` count; every other
statistic over the starts that did not diverge, null when all diverged). The
per-episode list is the report's own `per_episode` or, in the committed
folders, eval_final_episodes.json.gz beside it; from it come the tracking
fraction (docs/baselines.md) and the low-q corner / rest split.
RESULTS_DIR/baselines/*.json are reports of constant gains. Where
RESULTS_DIR/certification/<name>_seed<S>_<final|best>.json scored the same
actor on the same starts (same median return), its stable fraction and
diverged count are used: that is the evaluator's current verdict, which the
older reports of the default recipe predate ("stable_source" names the file).
The per-episode optimum comes from docs/data/gain_fit_200.json (same 200
starts). Prints a Markdown table and writes the numbers as strict JSON.
"""
import csv
import gzip
import io
import itertools
import json
import pathlib
import sys

import numpy as np
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[2]
LOW_Q_CORNER = "M0 < 2.5 and h0 > 11500 m"
DEFAULT = "aeropilot"
BEST_CONSTANT = "best constant vector (1.096, 0.0092, 8.84, -0.256)"
TEXTBOOK = "textbook (1.2, 0.01, 5, -0.25)"

# Every evaluated group, and the reference each is compared with (same seeds).
COMPARED = {
    "paper": DEFAULT,
    "abl_no_action_repeat": DEFAULT, "abl_policy_critic": DEFAULT, "abl_paper_map": DEFAULT,
    "abl_td3": DEFAULT, "abl_paper_noise": DEFAULT, "abl_no_warm_start": DEFAULT,
    "abl_no_critic_warmup": DEFAULT,
    "aeropilot_unshaped": DEFAULT, "aeropilot_no_normalisation": DEFAULT,
    "paper_unshaped": "paper", "paper_no_normalisation": "paper", "paper_fixed_setpoint": "paper",
}
TRAINED_ONLY = ("paper_fin_scratch",)  # fin-mode actors: the evaluator flies gain policies only
ABLATIONS = [("abl_no_action_repeat", "no action repeat"),
             ("abl_policy_critic", "critic sees (alpha, M, h) only"),
             ("abl_paper_map", "paper action map"),
             ("abl_no_warm_start", "no warm start"),
             ("abl_no_critic_warmup", "no critic warm-up"),
             ("abl_paper_noise", "paper noise sigma 0.1"),
             ("abl_td3", "+ TD3 options")]
# Where the seed-1 final actor's schedule is shown (alpha [deg], Mach, h [m]).
SCHEDULE_POINTS = [("(0 deg, 3.0, 10 km)", 0.0, 3.0, 10000.0),
                   ("(17 deg, 2.1, 13.5 km), the low-q corner", 17.0, 2.1, 13500.0),
                   ("(-14 deg, 3.9, 6.2 km), high dynamic pressure", -14.0, 3.9, 6200.0)]


def runs(results, name):
    return sorted((results / name).glob("seed*"), key=lambda d: int(d.name[4:])) \
        if (results / name).is_dir() else []


def load(path):
    return json.loads(path.read_text()) if path.is_file() else None


def read_maybe_gzip(path):
    """The text of path, or of path.gz when only that exists; None when neither does."""
    if path.is_file():
        return path.read_text()
    gz = path.with_name(path.name + ".gz")
    return gzip.decompress(gz.read_bytes()).decode() if gz.is_file() else None


def curve(run_dir):
    rows = list(csv.DictReader(io.StringIO(read_maybe_gzip(run_dir / "episodes.csv"))))
    return np.array([float(r["average"]) for r in rows])


def number(x):
    """A JSON statistic as a float (null, i.e. no such value, as NaN)."""
    return float("nan") if x is None else float(x)


def tracks(e):
    """docs/baselines.md: not diverged and |a_z(2 s) - a_zc| < 20 % of |a_zc|."""
    return not e["terminated"] and e["final_error_pct"] is not None and e["final_error_pct"] < 20.0


def per_episode(path, rep):
    if "per_episode" in rep:
        return rep["per_episode"]
    text = read_maybe_gzip(path.with_name(path.stem + "_episodes.json"))
    return json.loads(text) if text is not None else None


def load_eval(path):
    """An aeropilot-evaluate report with the table's derived numbers (None if absent)."""
    rep = load(path)
    if rep is None:
        return None
    out = {"median_return": rep["median_return"],
           "mean_return": rep["metrics"]["episode_return"]["mean"],
           "fraction_stable": rep["fraction_stable"],
           "diverged": rep["diverged"],
           "episodes": rep["episodes"],
           "decision_interval": rep["decision_interval"],
           "stable_source": str(path.name),
           "fraction_tracking": None, "low_q_corner": None, "rest": None, "per_episode": None}
    eps = per_episode(path, rep)
    if eps is not None:
        ret = np.array([e["return"] for e in eps])
        corner = np.array([e["mach0"] < 2.5 and e["h0_m"] > 11500 for e in eps])
        out.update(fraction_tracking=float(np.mean([tracks(e) for e in eps])),
                   low_q_corner={"definition": LOW_Q_CORNER, "count": int(corner.sum()),
                                 "median_return": float(np.median(ret[corner])) if corner.any() else None},
                   rest={"count": int((~corner).sum()),
                         "median_return": float(np.median(ret[~corner])) if (~corner).any() else None},
                   per_episode=eps)
    return out


def current_verdict(results, name, run_dir, which, rep):
    """The certification's stable fraction for the same actor on the same starts, if any."""
    path = results / "certification" / f"{name}_{run_dir.name}_{which}.json"
    cert = load(path)
    if cert is None:
        return rep
    ev = cert["evaluate"]
    if ev["first_seed"] != 1000000 or ev["episodes"] != rep["episodes"] or \
            not np.isclose(ev["median_return"], rep["median_return"], rtol=1e-12, atol=0):
        raise SystemExit(f"{path}: not the actor of {run_dir} on the same starts")
    return dict(rep, fraction_stable=ev["fraction_stable"], diverged=ev["diverged"],
                stable_source=str(path.relative_to(results)))


def rank_test(a, b):
    """Exact two-sided Mann-Whitney test of samples a against b: U of a, p."""
    a, b = list(a), list(b)
    pooled = a + b

    def u(x, y):
        return sum((xi > yi) + 0.5 * (xi == yi) for xi in x for yi in y)

    centre = len(a) * len(b) / 2
    observed = abs(u(a, b) - centre)
    splits = list(itertools.combinations(range(len(pooled)), len(a)))
    extreme = 0
    for idx in splits:
        x = [pooled[i] for i in idx]
        y = [pooled[i] for i in range(len(pooled)) if i not in idx]
        extreme += abs(u(x, y) - centre) >= observed - 1e-12
    return u(a, b), extreme / len(splits)


def band(ax, results, name, label, color):
    dirs = [d for d in runs(results, name) if read_maybe_gzip(d / "episodes.csv") is not None]
    if not dirs:
        return
    curves = [curve(d) for d in dirs]
    n = min(len(c) for c in curves)
    a = np.array([c[:n] for c in curves])
    x = np.arange(1, n + 1)
    ax.plot(x, a.mean(axis=0), color=color, lw=1.2,
            label=f"{label} ({len(dirs)} seed{'s' if len(dirs) > 1 else ''})")
    if len(dirs) > 1:
        ax.fill_between(x, a.min(axis=0), a.max(axis=0), color=color, alpha=0.2)


def style(ax, title):
    ax.set_yscale("symlog", linthresh=10.0)
    ax.set_xlabel("episode")
    ax.set_title(title, fontsize="medium")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="best")


def figure(results, out, title, groups):
    fig, ax = plt.subplots(figsize=(8, 4.2))
    for k, (name, label) in enumerate(groups):
        band(ax, results, name, label, f"C{k}")
    ax.set_ylabel("30-episode average training return")
    style(ax, title)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def ablation_figure(results, out):
    """One panel per ablation, each against the default: eight bands in one axis are unreadable."""
    present = [(n, l) for n, l in ABLATIONS if runs(results, n)]
    cols = 4
    rows = max(1, -(-len(present) // cols))
    fig, axes = plt.subplots(rows, cols, figsize=(14, 3.4 * rows), sharex=True, sharey=True, squeeze=False)
    for ax, (name, label) in zip(axes.flat, present):
        band(ax, results, DEFAULT, "default", "C0")
        band(ax, results, name, label, "C3")
        style(ax, label)
    for ax in list(axes.flat)[len(present):]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("30-episode average")
    fig.suptitle("Ablations of the default recipe (one lever undone, or TD3 added): "
                 "30-episode average training return, mean and min-max over seeds")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def quality_figure(base, per_start, opt_returns, out):
    """Return per start of the baselines and the default's final actors; where they win."""
    best = base[BEST_CONSTANT]
    bc = np.array([e["return"] for e in best["per_episode"]])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    data = [np.array([e["return"] for e in base[TEXTBOOK]["per_episode"]]), bc]
    labels = ["textbook\nconstant", "best\nconstant"]
    if opt_returns:
        data.append(np.array(opt_returns))
        labels.append("per-episode\noptimum")
    for seed, r in per_start:
        data.append(r)
        labels.append(f"default\n{seed}")
    axes[0].boxplot([np.clip(d, -200, 0) for d in data], labels=labels, showfliers=True)
    axes[0].set_ylim(-60, 0)
    axes[0].set_ylabel("shaped return (axis cut at -60)")
    axes[0].grid(True, alpha=0.3)
    axes[0].set_title("Return per start, 200 evaluation starts")
    gain = np.mean([r for _, r in per_start], axis=0) - bc
    m0 = np.array([e["mach0"] for e in best["per_episode"]])
    h0 = np.array([e["h0_m"] for e in best["per_episode"]])
    sc = axes[1].scatter(m0, h0 / 1000, c=np.clip(gain, -10, 10), cmap="RdBu", vmin=-10, vmax=10, s=18)
    fig.colorbar(sc, ax=axes[1], label="default final actors (mean of seeds) - best constant")
    axes[1].set_xlabel("M0")
    axes[1].set_ylabel("h0 [km]")
    axes[1].set_title("Where the learnt schedule wins (blue) or loses (red)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    corner = (m0 < 2.5) & (h0 > 11500)
    high_q = (m0 > 3.2) & (h0 < 9000)
    a0 = np.array([e["alpha0_deg"] for e in best["per_episode"]])
    worst = np.argsort(gain)[:5]
    return {"wins": int(np.sum(gain > 0)), "losses": int(np.sum(gain < 0)),
            "losses_by_more_than_1": int(np.sum(gain < -1)),
            "median_gain": float(np.median(gain)),
            "low_q_corner_median_gain": float(np.median(gain[corner])),
            "rest_median_gain": float(np.median(gain[~corner])),
            "high_q": {"definition": "M0 > 3.2 and h0 < 9000 m", "count": int(high_q.sum()),
                       "median_gain": float(np.median(gain[high_q]))},
            "largest_losses": [{"start": int(i), "alpha0_deg": float(a0[i]), "mach0": float(m0[i]),
                                "h0_m": float(h0[i]), "gain": float(gain[i]), "best_constant": float(bc[i])}
                               for i in worst]}


def schedule(actor):
    """The gains of a gains-mode actor at SCHEDULE_POINTS (the installed client's numpy loader)."""
    from aeropilot.policy import Policy  # noqa: E402  (only this figure needs the client)
    policy = Policy.load(actor)
    rows = []
    for label, alpha_deg, mach, h in SCHEDULE_POINTS:
        gains = policy.act(np.array([np.radians(alpha_deg), mach, h]))
        rows.append({"observation": label, "alpha_deg": alpha_deg, "mach": mach, "h_m": h,
                     "gains": dict(zip(policy.action_names, map(float, gains)))})
    return rows


def group_numbers(results, name):
    """Per seed, for the final and the best-episode actor: evaluation and training numbers."""
    out = {}
    dirs = runs(results, name)
    train = [(d, load(d / "summary.json")) for d in dirs]
    train = [(d, s) for d, s in train if s is not None]
    if not train:
        return out, {}
    common = {"seeds": [d.name for d, _ in train],
              "best_training_return": [s["best_return"] for _, s in train],
              "best_episode": [s["best_episode"] for _, s in train],
              "final_average": [s["final_average"] for _, s in train],
              "training_episodes_diverged": [s["episodes_diverged"] for _, s in train],
              "wall_s": [s["wall_s"] for _, s in train],
              "updates": [s["updates"] for _, s in train],
              "env_steps": [s["env_steps"] for _, s in train],
              "time_s": [s["time_s"] for _, s in train]}
    out[f"{name}/training"] = common
    reps = {}
    for which in ("final", "best"):
        rs = [(d, load_eval(d / f"eval_{which}.json")) for d, _ in train]
        rs = [(d, current_verdict(results, name, d, which, r)) for d, r in rs if r]
        if not rs:
            continue
        reps[which] = rs
        med = [r["median_return"] for _, r in rs]
        out[f"{name}/{which}"] = {
            "seeds": [d.name for d, _ in rs],
            "median_return": med,
            "mean_of_medians": float(np.mean(med)),
            "range_of_medians": [float(min(med)), float(max(med))],
            "mean_return_not_diverged": [r["mean_return"] for _, r in rs],
            "fraction_stable": [r["fraction_stable"] for _, r in rs],
            "diverged": [r["diverged"] for _, r in rs],
            "stable_source": [r["stable_source"] for _, r in rs],
            "fraction_tracking": [r["fraction_tracking"] for _, r in rs],
            "low_q_corner_median_return": [r["low_q_corner"]["median_return"] if r["low_q_corner"] else None
                                           for _, r in rs],
            "rest_median_return": [r["rest"]["median_return"] if r["rest"] else None for _, r in rs],
            "decision_interval": [r["decision_interval"] for _, r in rs],
            "episodes": [r["episodes"] for _, r in rs]}
    return out, reps


def mean_or_none(values):
    values = [number(v) for v in values if v is not None]
    return float(np.nanmean(values)) if values and not all(np.isnan(values)) else None


def fmt(v):
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return ""
    return f"{v:.2f}" if isinstance(v, float) else str(v)


def strict(x):
    """Strict JSON: a number that does not exist (NaN, inf) is null."""
    if isinstance(x, dict):
        return {k: strict(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [strict(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if np.isfinite(x) else None
    if isinstance(x, (np.integer, np.bool_)):
        return x.item()
    return x


def main(argv):
    results, figdir = pathlib.Path(argv[1]), pathlib.Path(argv[2])
    summary_path = pathlib.Path(argv[3]) if len(argv) > 3 else None
    figdir.mkdir(parents=True, exist_ok=True)
    made = []
    if runs(results, DEFAULT):
        made.append(figure(results, figdir / "results_default_recipe.png",
                           f"Default recipe (aeropilot.yaml), {len(runs(results, DEFAULT))} seeds: "
                           "30-episode average training return (mean, min-max band)",
                           [(DEFAULT, "default recipe (aeropilot.yaml)")]))
    if runs(results, "paper"):
        made += [
            figure(results, figdir / "results_default_vs_paper.png",
                   "Default recipe against the literal paper recipe (mean, min-max band)",
                   [(DEFAULT, "default recipe (aeropilot.yaml)"), ("paper", "literal recipe (paper.yaml)")]),
            figure(results, figdir / "results_shaped_unshaped.png",
                   "Shaped against unshaped reward (unshaped returns are against a_zc)",
                   [(DEFAULT, "default, shaped"), ("aeropilot_unshaped", "default, unshaped"),
                    ("paper", "paper, shaped"), ("paper_unshaped", "paper, unshaped")]),
            figure(results, figdir / "results_normalisation.png",
                   "Observation normalisation on against off",
                   [(DEFAULT, "default, normalised"), ("aeropilot_no_normalisation", "default, raw"),
                    ("paper", "paper, normalised"), ("paper_no_normalisation", "paper, raw")]),
            figure(results, figdir / "results_setpoint_scratch.png",
                   "Paper recipe: random envelope starts, one set point, fin from scratch",
                   [("paper", "gains, random starts"), ("paper_fixed_setpoint", "gains, fixed set point"),
                    ("paper_fin_scratch", "fin from scratch, fixed set point")])]
    if any(runs(results, n) for n, _ in ABLATIONS):
        made.append(ablation_figure(results, figdir / "results_ablations.png"))

    columns = ["policy", "seeds", "median return (mean over seeds)", "mean return, not diverged",
               "stable (mean over seeds)", "diverged (sum over seeds)", "tracking (mean over seeds)", "low-q corner median", "rest median"]
    table, numbers = [], {}
    base = {TEXTBOOK: load_eval(results / "baselines" / "textbook.json"),
            BEST_CONSTANT: load_eval(results / "baselines" / "best_constant.json")}
    for label, rep in base.items():
        if rep:
            numbers[f"baselines/{label}"] = {k: v for k, v in rep.items() if k != "per_episode"}
            table.append([label, "-", rep["median_return"], rep["mean_return"], rep["fraction_stable"],
                          rep["diverged"], rep["fraction_tracking"], rep["low_q_corner"]["median_return"],
                          rep["rest"]["median_return"]])
    fit = load(REPO / "docs" / "data" / "gain_fit_200.json")
    opt_returns = None
    if fit and "per_episode_optimum" in fit:
        opt = fit["per_episode_optimum"]
        opt_returns = opt.get("returns")
        table.append(["per-episode optimal constant gains (docs/baselines.md)", "-", opt["median_return"],
                      None, None, None, None, None, None])

    reps = {}
    for name in [DEFAULT] + list(COMPARED) + list(TRAINED_ONLY):
        found, reps[name] = group_numbers(results, name)
        numbers.update(found)
        for which, rs in reps[name].items():
            r = [x for _, x in rs]
            table.append([f"{name} {which} actor", len(r), float(np.mean([x["median_return"] for x in r])),
                          mean_or_none([x["mean_return"] for x in r]),
                          float(np.mean([x["fraction_stable"] for x in r])),
                          int(sum(x["diverged"] for x in r)),
                          mean_or_none([x["fraction_tracking"] for x in r]),
                          mean_or_none([x["low_q_corner"]["median_return"] if x["low_q_corner"] else None for x in r]),
                          mean_or_none([x["rest"]["median_return"] if x["rest"] else None for x in r])])

    # Each group's final actors against its reference's, seed for seed and by rank.
    comparisons = {}
    for name, ref in COMPARED.items():
        a, b = numbers.get(f"{name}/final"), numbers.get(f"{ref}/final")
        if not a or not b:
            continue
        u, p = rank_test(a["median_return"], b["median_return"])
        same = {s: m for s, m in zip(b["seeds"], b["median_return"])}
        comparisons[name] = {
            "against": f"{ref}/final", "u": u, "p_two_sided": p, "n": [len(a["seeds"]), len(b["seeds"])],
            "difference_same_seed": {s: m - same[s] for s, m in zip(a["seeds"], a["median_return"]) if s in same},
            "below_every_reference_seed": bool(max(a["median_return"]) < min(b["median_return"])),
            "above_every_reference_seed": bool(min(a["median_return"]) > max(b["median_return"])),
            "seeds_below_best_constant": int(sum(m < base[BEST_CONSTANT]["median_return"]
                                                 for m in a["median_return"])) if base[BEST_CONSTANT] else None}

    # Runs that are not evaluated (fin mode) compare by their final 30-episode training average,
    # at the one set point both train on.
    for name, ref in (("paper_fin_scratch", "paper_fixed_setpoint"),):
        a, b = numbers.get(f"{name}/training"), numbers.get(f"{ref}/training")
        if a and b:
            u, p = rank_test(a["final_average"], b["final_average"])
            comparisons[name] = {"against": f"{ref}/training", "quantity": "final_average", "u": u,
                                 "p_two_sided": p, "n": [len(a["seeds"]), len(b["seeds"])]}

    print("| " + " | ".join(columns) + " |")
    print("|" + "---|" * len(columns))
    for row in table:
        print("| " + " | ".join(fmt(v) for v in row) + " |")

    if base[BEST_CONSTANT] and base[TEXTBOOK] and reps.get(DEFAULT, {}).get("final"):
        per_start = [(d.name, np.array([e["return"] for e in r["per_episode"]]))
                     for d, r in reps[DEFAULT]["final"] if r["per_episode"] is not None]
        if per_start:
            made.append(figdir / "results_policy_quality.png")
            numbers["default_minus_best_constant"] = quality_figure(base, per_start, opt_returns, made[-1])
    actor = results / DEFAULT / "seed1" / "final_actor.apck"
    if actor.is_file():
        numbers["schedule_default_seed1_final"] = {"actor": str(actor.relative_to(results)),
                                                   "points": schedule(actor)}
    if summary_path:
        summary_path.write_text(json.dumps(strict({"columns": columns, "table": table, "runs": numbers,
                                                   "comparisons": comparisons}),
                                           indent=1, allow_nan=False) + "\n")
    for m in made:
        print(m, file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv)
