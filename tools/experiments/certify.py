"""Certifies policies the way the paper does, through an eval server (EvalService).

    certify.py EVAL_ADDRESS RESULTS_DIR OUT_DIR [--samples 1000] [--heldout 1000]

For the gain-scheduled baseline, the textbook and the best constant gains and every
RESULTS_DIR/aeropilot/seed<S>/{final,best}_actor.apck (at the checkpoint's own decision
interval), it asks the server for
- Evaluate on the project's 200 evaluation starts (env seeds 1000000..) and on the held-out
  starts (env seeds 2000000.., never used for any choice), with the trainer's divergence rule;
- Margins at 6, 8 and 10 km (the paper's nonlinear method, its PM reliability rule and the
  linear cross-check; pass: GM > 6 dB and PM > 45 deg on the verdict's basis);
- Robustness, +-40 % on the nine coefficients: --samples draws at the paper's scenario
  (alpha0 0, Mach 3, 10 km) and --samples draws over the 200 evaluation starts (draw i flies
  start i mod 200), the same divergence rule.
It writes OUT_DIR/<policy>.json per policy, OUT_DIR/certification.json (all of them, and the
verdicts), OUT_DIR/table.md (the certification table of docs/results.md) and the figures
OUT_DIR/certify_margins_<policy>.png (the paper's margin figures: responses at the critical gain
and delay beside the nominal one, for the baseline and the seed-1 final actor),
OUT_DIR/certify_robustness.png (the paper's robustness figure: a_z under +-40 % at the paper's
scenario, every final actor and the baseline) and OUT_DIR/certify_margins.png (GM and PM of
every policy at every height against the thresholds). All JSON is strict (inf and NaN: null).
"""
import argparse
import json
import math
import pathlib
import sys

import grpc

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "client" / "python"))
from aeropilot.v1 import env_pb2, eval_pb2, eval_pb2_grpc  # noqa: E402

HEIGHTS = (6000.0, 8000.0, 10000.0)
MIN_GM_DB, MIN_PM_DEG, MIN_ROBUST_STABLE = 6.0, 45.0, 0.98
DIVERGENCE = dict(alpha_limit_deg=60.0, reward_floor=-10.0, diverged_step_reward=-10.0)
BEST_CONSTANT = (1.096179020735217, 0.009199828271947588, 8.840776950745418, -0.2561644015625705)
TEXTBOOK = (1.2, 0.01, 5.0, -0.25)


def finite(x):
    return x if isinstance(x, (int, bool)) or (isinstance(x, float) and math.isfinite(x)) else None


def strict(x):
    if isinstance(x, dict):
        return {k: strict(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [strict(v) for v in x]
    if isinstance(x, float):
        return finite(x)
    return x


class Server:
    def __init__(self, address, timeout_s=1800):
        self.channel = grpc.insecure_channel(address,
                                             options=[("grpc.max_receive_message_length", -1)])
        self.stub = eval_pb2_grpc.EvalServiceStub(self.channel)
        self.timeout_s = timeout_s

    def call(self, name, request):
        result = None
        for message in getattr(self.stub, name)(request, timeout=self.timeout_s):
            if message.HasField("result"):
                result = message.result
        if result is None:
            raise RuntimeError(f"{name}: the stream ended without a result")
        return result


def summary(s):
    metrics = {m.metric: {"median": m.median, "p10": m.p10, "p90": m.p90, "worst": m.worst,
                          "mean": m.mean} for m in s.metrics}
    return {"episodes": s.episodes, "fraction_stable": s.fraction_stable,
            "median_return": s.median_return, "diverged": s.diverged, "metrics": metrics}


def evaluate(server, policy, seed, count):
    req = eval_pb2.EvaluateRequest(policy=policy, include_episodes=True,
                                   defaults=env_pb2.EpisodeOptions(**DIVERGENCE))
    for i in range(count):
        req.scenarios.add().seed = seed + i
    r = server.call("Evaluate", req)
    tracking = sum(1 for e in r.episodes
                   if not e.metrics.terminated and e.metrics.final_error_pct < 20.0)
    out = summary(r.summary)
    out.update(first_seed=seed, decision_interval=r.decision_interval,
               fraction_tracking=tracking / len(r.episodes),
               returns=[e.metrics.episode_return for e in r.episodes])
    return out


def robustness(server, policy, samples, scenarios, seed, trajectories=False):
    req = eval_pb2.RobustnessRequest(policy=policy, samples=samples, uncertainty=0.4, seed=seed,
                                     scenarios=scenarios, include_samples=trajectories,
                                     include_trajectories=trajectories)
    r = server.call("Robustness", req)
    return r


def margins(server, policy):
    r = server.call("Margins", eval_pb2.MarginsRequest(policy=policy, heights_m=HEIGHTS,
                                                       include_responses=True))
    rows = []
    for h in r.heights:
        lin = h.linear
        rows.append({
            "height_m": h.height_m, "gm_db": h.gm_db, "pm_deg": h.pm_deg,
            "gm_pass": h.gm_pass, "pm_pass": h.pm_pass, "pm_reliable": h.pm_reliable,
            "pm_unreliable_reason": h.pm_unreliable_reason,
            "pm_verdict_basis": h.pm_verdict_basis, "critical_gain": h.critical_gain,
            "critical_delay_s": h.critical_delay_s, "oscillation_hz": h.oscillation_hz,
            "oscillation_measured_on": h.oscillation_measured_on,
            "linear": {"closed_loop_stable": lin.closed_loop_stable, "gm_db": lin.gm_db,
                       "pm_deg": lin.pm_deg, "critical_delay_s": lin.critical_delay_s,
                       "alpha_trim_deg": math.degrees(lin.alpha_trim_rad)}})
    return r.decision_interval, rows, r


def policies(results, fixed=True):
    if fixed:
        yield "baseline", eval_pb2.Policy(name="baseline", baseline=eval_pb2.BaselinePolicy())
        for name, g in (("textbook", TEXTBOOK), ("best_constant", BEST_CONSTANT)):
            yield name, eval_pb2.Policy(name=name, constant_gains=eval_pb2.GainVector(
                k_dc=g[0], k_a=g[1], k_i=g[2], k_g=g[3]))
    for seed_dir in sorted((results / "aeropilot").glob("seed*"),
                           key=lambda p: int(p.name[4:])):
        for which in ("final", "best"):
            path = seed_dir / f"{which}_actor.apck"
            if path.exists():
                name = f"aeropilot_{seed_dir.name}_{which}"
                yield name, eval_pb2.Policy(name=name, checkpoint=path.read_bytes())


def verdict(m, robust):
    """The paper's certificate: GM > 6 dB and PM > 45 deg (on each PM's verdict basis) at every
    height and at least 98 % stable under +-40 % at the paper's scenario; the envelope
    robustness (the same threshold over the evaluation starts) is a stricter check beside it."""
    gm_ok = all(h["gm_pass"] for h in m)
    pm_ok = all(h["pm_pass"] for h in m)
    paper_ok = robust[0]["fraction_stable"] >= MIN_ROBUST_STABLE
    envelope_ok = robust[1]["fraction_stable"] >= MIN_ROBUST_STABLE
    return {"gm_pass": gm_ok, "pm_pass": pm_ok, "robust_paper_scenario_pass": paper_ok,
            "robust_envelope_pass": envelope_ok, "certified": gm_ok and pm_ok and paper_ok}


def margin_figure(plt, name, raw, path):
    fig, axes = plt.subplots(len(raw.heights), 2, figsize=(11, 2.6 * len(raw.heights)),
                             squeeze=False)
    for row, h in enumerate(raw.heights):
        for col, (resp, label, value) in enumerate((
                (h.gain_response, "critical gain", f"GM {h.gm_db:.1f} dB"),
                (h.delay_response, "critical delay",
                 f"PM {h.pm_deg:.1f} deg ({h.pm_verdict_basis}), "
                 f"dt {1000 * h.critical_delay_s:.1f} ms"))):
            ax = axes[row][col]
            ax.plot(h.nominal_response.t, h.nominal_response.az, "k", lw=1, label="nominal")
            ax.plot(resp.t, resp.az, "r", lw=1, label=f"just unstable ({label})")
            ax.set_ylim(-100, 250)
            ax.set_title(f"{h.height_m / 1000:.0f} km: {value}", fontsize=9)
            ax.set_ylabel("a_z [m/s^2]")
            if row == 0:
                ax.legend(fontsize=8, loc="upper right")
        axes[-1][0].set_xlabel("t [s]")
        axes[-1][1].set_xlabel("t [s]")
    fig.suptitle(f"{name}: margin trials (alpha0 0, Mach 3, 100 m/s^2; decision interval "
                 f"{raw.decision_interval})")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("address")
    p.add_argument("results", type=pathlib.Path)
    p.add_argument("out", type=pathlib.Path)
    p.add_argument("--samples", type=int, default=1000)
    p.add_argument("--heldout", type=int, default=1000)
    p.add_argument("--learnt-only", action="store_true",
                   help="certify the actors alone (the baseline and constant gains flown elsewhere)")
    p.add_argument("--bound", type=pathlib.Path,
                   default=pathlib.Path(__file__).resolve().parents[2] / "docs/data/gain_fit_200.json",
                   help="aeropilot-gain-fit output: the per-episode bound's row")
    args = p.parse_args(argv[1:])
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    args.out.mkdir(parents=True, exist_ok=True)
    server = Server(args.address)
    paper = env_pb2.EpisodeOptions(alpha0_deg=0.0, mach0=3.0, h0_m=10000.0, **DIVERGENCE)
    starts = [env_pb2.EpisodeOptions(seed=1000000 + i, **DIVERGENCE) for i in range(200)]
    everything, bundles = {}, {}
    for name, policy in policies(args.results, fixed=not args.learnt_only):
        print(f"certify: {name}", file=sys.stderr, flush=True)
        interval, m, raw = margins(server, policy)
        rob = []
        for label, scenarios, seed in (("paper_scenario", [paper], 11), ("envelope", starts, 12)):
            r = robustness(server, policy, args.samples, scenarios, seed)
            s = summary(r.summary)
            s.update(scenarios=label, uncertainty=r.uncertainty, seed=seed,
                     decision_interval=r.decision_interval)
            rob.append(s)
        record = {
            "policy": name, "decision_interval": interval,
            "evaluate": evaluate(server, policy, 1000000, 200),
            "heldout": evaluate(server, policy, 2000000, args.heldout),
            "margins": m, "robustness": rob, "verdict": verdict(m, rob),
            "thresholds": {"gm_db": MIN_GM_DB, "pm_deg": MIN_PM_DEG,
                           "robust_fraction_stable": MIN_ROBUST_STABLE},
        }
        everything[name] = record
        (args.out / f"{name}.json").write_text(json.dumps(strict(record), indent=1,
                                                          allow_nan=False) + "\n")
        if name == "baseline" or name.endswith("final"):
            bundles[name] = robustness(server, policy, 40, [paper], 11, trajectories=True)
        if name in ("baseline", "aeropilot_seed1_final"):
            margin_figure(plt, name, raw, args.out / f"certify_margins_{name}.png")
    (args.out / "certification.json").write_text(
        json.dumps(strict({k: {kk: vv for kk, vv in v.items() if kk not in ("evaluate", "heldout")}
                           | {"evaluate": {kk: vv for kk, vv in v["evaluate"].items()
                                           if kk != "returns"},
                              "heldout": {kk: vv for kk, vv in v["heldout"].items()
                                          if kk != "returns"}}
                           for k, v in everything.items()}), indent=1, allow_nan=False) + "\n")
    write_table(everything, args.out / "table.md")
    write_headline(everything, args.bound, args.out / "headline.md")
    robustness_figure(plt, bundles, args.out / "certify_robustness.png")
    margins_summary_figure(plt, everything, args.out / "certify_margins.png")


def fmt(x, digits=1):
    return "inf" if x is None or (isinstance(x, float) and math.isinf(x)) else f"{x:.{digits}f}"


def write_table(everything, path):
    lines = ["| policy | interval | median return, 200 / held-out 1000 | stable 200 / held-out | "
             "GM 6/8/10 km [dB] (linear) | PM 6/8/10 km [deg] (linear) | PM basis | "
             "+-40 % stable: paper scenario / envelope | certified |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, r in everything.items():
        m = r["margins"]
        gm = " / ".join(fmt(h["gm_db"]) + ("" if h["gm_pass"] else " **F**") for h in m)
        gml = " / ".join(fmt(h["linear"]["gm_db"]) for h in m)
        pm = " / ".join(fmt(h["pm_deg"]) + ("" if h["pm_reliable"] else "*")
                        + ("" if h["pm_pass"] else " **F**") for h in m)
        pml = " / ".join(fmt(h["linear"]["pm_deg"]) for h in m)
        basis = ", ".join(sorted({h["pm_verdict_basis"].split(" (")[0] for h in m}))
        rob = " / ".join(f"{100 * x['fraction_stable']:.1f} %"
                         + ("" if x["fraction_stable"] >= MIN_ROBUST_STABLE else " **F**")
                         for x in r["robustness"])
        e, ho = r["evaluate"], r["heldout"]
        lines.append(
            f"| {name} | {r['decision_interval']} | {e['median_return']:.2f} / "
            f"{ho['median_return']:.2f} | {100 * e['fraction_stable']:.1f} / "
            f"{100 * ho['fraction_stable']:.1f} % | {gm} ({gml}) | {pm} ({pml}) | {basis} | "
            f"{rob} | {'yes' if r['verdict']['certified'] else '**no**'} |")
    path.write_text("\n".join(lines) + "\n")


def spread(values, fmt_one):
    """median over seeds (min..max)"""
    v = sorted(values)
    med = v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])
    return f"{fmt_one(med)} ({fmt_one(v[0])}..{fmt_one(v[-1])})"


def write_headline(everything, bound_path, path, label="default recipe"):
    """One row per policy; the learnt rows (`label`) are medians over seeds with min..max."""
    pct = lambda x: f"{100 * x:.1f}"  # noqa: E731
    num = lambda x: f"{x:.2f}"  # noqa: E731
    lines = ["| policy | median shaped return, 200 eval starts | held-out 1000 starts | stable % "
             "(200 / held-out) | tracking % (200 / held-out) | GM 6 / 8 / 10 km [dB], lowest | "
             "PM 6 / 8 / 10 km [deg], lowest | margins GM > 6, PM > 45 | +-40 % stable %: paper "
             "scenario / envelope | certified (margins, paper scenario >= 98 %) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    groups = [("gain-scheduled baseline", ["baseline"]),
              ("constant (1.2, 0.01, 5, -0.25)", ["textbook"]),
              ("best single constant vector", ["best_constant"])]
    if bound_path and bound_path.exists():
        b = json.loads(bound_path.read_text())["per_episode_optimum"]["median_return"]
        groups.append((f"per-episode optimal constant gains: {b:.2f} (docs/baselines.md)", []))
    for which in ("final", "best"):
        names = [n for n in everything if n.startswith("aeropilot_seed") and n.endswith(which)]
        if names:
            groups.append((f"{label}, {which}{'-episode' if which == 'best' else ''} actor, "
                           f"{len(names)} seed{'s' if len(names) != 1 else ''}", names))
    for label, names in groups:
        if not names:
            lines.append(f"| {label} | | | | | | | | | |")
            continue
        rs = [everything[n] for n in names if n in everything]
        if not rs:  # a certification of learnt actors alone
            continue
        col = lambda f, fm: spread([f(r) for r in rs], fm) if len(rs) > 1 else fm(f(rs[0]))  # noqa: E731
        heights = range(len(rs[0]["margins"]))
        gm = " / ".join(fmt(min(r["margins"][j]["gm_db"] for r in rs)) for j in heights)
        pm = " / ".join(fmt(min(r["margins"][j]["pm_deg"] if r["margins"][j]["pm_reliable"]
                                else r["margins"][j]["linear"]["pm_deg"] for r in rs))
                        for j in heights)
        margins_ok = sum(r["verdict"]["gm_pass"] and r["verdict"]["pm_pass"] for r in rs)
        certified = sum(r["verdict"]["certified"] for r in rs)
        lines.append(
            f"| {label} | {col(lambda r: r['evaluate']['median_return'], num)} | "
            f"{col(lambda r: r['heldout']['median_return'], num)} | "
            f"{col(lambda r: r['evaluate']['fraction_stable'], pct)} / "
            f"{col(lambda r: r['heldout']['fraction_stable'], pct)} | "
            f"{col(lambda r: r['evaluate']['fraction_tracking'], pct)} / "
            f"{col(lambda r: r['heldout']['fraction_tracking'], pct)} | {gm} | {pm} | "
            f"{margins_ok} of {len(rs)} | "
            f"{col(lambda r: r['robustness'][0]['fraction_stable'], pct)} / "
            f"{col(lambda r: r['robustness'][1]['fraction_stable'], pct)} | "
            f"{certified} of {len(rs)} |")
    path.write_text("\n".join(lines) + "\n")


def robustness_figure(plt, bundles, path):
    fig, axes = plt.subplots(1, len(bundles), figsize=(3.2 * len(bundles), 3.2), sharey=True,
                             squeeze=False)
    for ax, (name, r) in zip(axes[0], bundles.items()):
        for s in r.samples:
            st = s.trajectory.states
            ax.plot([x.t for x in st], [x.az for x in st], lw=0.5, alpha=0.6)
        ax.set_title(f"{name}\nstable {100 * r.summary.fraction_stable:.0f} % of "
                     f"{r.summary.episodes}", fontsize=8)
        ax.set_xlabel("t [s]")
    axes[0][0].set_ylabel("a_z [m/s^2]")
    fig.suptitle("+-40 % on the nine aerodynamic coefficients, alpha0 0, Mach 3, 10 km", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def margins_summary_figure(plt, everything, path):
    fig, (a_gm, a_pm) = plt.subplots(1, 2, figsize=(12, 4))
    names = list(everything)
    for i, name in enumerate(names):
        for j, h in enumerate(everything[name]["margins"]):
            x = i + 0.2 * (j - 1)
            color = ("tab:blue", "tab:orange", "tab:green")[j]
            gm = h["gm_db"] if math.isfinite(h["gm_db"]) else 40.0
            a_gm.plot(x, gm, "o", color=color, label=f"{h['height_m'] / 1000:.0f} km" if i == 0 else None)
            a_gm.plot(x, h["linear"]["gm_db"], "x", color=color)
            pm = min(h["pm_deg"], 180.0)
            a_pm.plot(x, pm, "o" if h["pm_reliable"] else "s", color=color,
                      mfc=color if h["pm_reliable"] else "none")
            a_pm.plot(x, h["linear"]["pm_deg"], "x", color=color)
    for ax, thr, label in ((a_gm, MIN_GM_DB, "GM [dB]"), (a_pm, MIN_PM_DEG, "PM [deg]")):
        ax.axhline(thr, color="r", lw=1)
        ax.set_xticks(range(len(names)))
        ax.set_xticklabels(names, rotation=60, ha="right", fontsize=7)
        ax.set_ylabel(label)
    a_gm.legend(fontsize=8)
    a_gm.set_title("gain margin (o nonlinear, x linear; red: 6 dB)", fontsize=9)
    a_pm.set_title("phase margin (o nonlinear, open square: flagged unreliable, x linear; "
                   "red: 45 deg)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    main(sys.argv)
