"""report.json and summary.md from the service's results."""
import json
import math

# EpisodeMetrics fields in table order, with their column headings.
METRICS = [
    ("episode_return", "return"),
    ("rise_time_s", "rise [s]"),
    ("overshoot_pct", "overshoot [%]"),
    ("undershoot_pct", "undershoot [%]"),
    ("settling_time_s", "settling [s]"),
    ("steady_state_error_pct", "ss error [%]"),
    ("peak_abs_delta_rad", "peak abs delta [rad]"),
    ("peak_abs_delta_dot_rad_s", "peak abs delta_dot [rad/s]"),
    ("final_error_pct", "final error [%]"),
]


def finite_or_none(x):
    """JSON has no inf/NaN: a time that never occurs (never settled) is null."""
    return x if isinstance(x, (int, float)) and math.isfinite(x) else None


def summary_dict(summary):
    return {
        "episodes": summary.episodes,
        "diverged": summary.diverged,  # left out of the metrics' statistics
        "median_return": finite_or_none(summary.median_return),
        "fraction_stable": summary.fraction_stable,
        "metrics": {m.metric: {"median": finite_or_none(m.median), "p10": finite_or_none(m.p10),
                               "p90": finite_or_none(m.p90), "worst": finite_or_none(m.worst),
                               "mean": finite_or_none(m.mean)}
                    for m in summary.metrics},
    }


def margins_list(result):
    out = []
    for h in result.heights:
        out.append({
            "height_m": h.height_m,
            "gm_db": finite_or_none(h.gm_db),
            "pm_deg": finite_or_none(h.pm_deg),
            "gm_pass": h.gm_pass,
            "pm_pass": h.pm_pass,
            "critical_gain": finite_or_none(h.critical_gain),
            "critical_delay_s": finite_or_none(h.critical_delay_s),
            "oscillation_hz": h.oscillation_hz,
            "oscillation_measured_on": h.oscillation_measured_on,
            "pm_reliable": h.pm_reliable,
            "pm_unreliable_reason": h.pm_unreliable_reason,
            "pm_verdict_basis": h.pm_verdict_basis,
            "linear": {"gm_db": finite_or_none(h.linear.gm_db),
                       "pm_deg": finite_or_none(h.linear.pm_deg),
                       "critical_delay_s": finite_or_none(h.linear.critical_delay_s),
                       "closed_loop_stable": h.linear.closed_loop_stable,
                       "alpha_trim_deg": math.degrees(h.linear.alpha_trim_rad)},
        })
    return out


def write_json(path, report):
    with open(path, "w") as f:
        json.dump(report, f, indent=2, allow_nan=False)
        f.write("\n")


def _fmt(x, digits=3):
    if x is None:
        return "never"
    if isinstance(x, bool):
        return "yes" if x else "no"
    return f"{x:.{digits}g}"


def _alpha_limit(report):
    limits = {p["evaluate"]["default_alpha_limit_deg"] for p in report["policies"].values()}
    return ", ".join(f"{x:g}" for x in sorted(limits)) or "-"


def markdown(report, figures):
    lines = ["# aeropilot evaluation report", ""]
    s = report["settings"]
    lines += [f"Server `{report['target']}`; Evaluate: {s['count']} envelope starts (seed "
              f"{s['seed']}); Robustness: {s['samples']} samples, +-{100 * s['uncertainty']:.0f} % "
              f"on the nine coefficients at alpha0 0, Mach 3, 10 km; Margins at "
              f"{', '.join(f'{h / 1000:g} km' for h in s['heights_m'])} (Mach 3, alpha0 0, "
              "100 m/s^2 step). Medians over the episodes that did not diverge (the diverged "
              "ones counted beside them; the robust return over all); 'never' = the time does "
              "not occur. An episode ends "
              "as diverged (not stable) when its state stops being finite or |alpha| exceeds "
              f"{_alpha_limit(report)} deg (the evaluator's default limit); each policy's gains "
              "are held for its decision interval (control steps of 0.01 s).", ""]
    lines += ["## Every policy against every metric", ""]
    head = ["policy", "decision interval", "stable", "diverged", *[h for _, h in METRICS],
            "robust stable", "robust diverged", "robust return"]
    heights = s["heights_m"]
    head += [f"GM {h / 1000:g} km [dB]" for h in heights] + [f"PM {h / 1000:g} km [deg]"
                                                              for h in heights]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for name, p in report["policies"].items():
        ev, rb = p["evaluate"], p["robustness"]
        row = [f"`{name}`", str(p["decision_interval"]), f"{100 * ev['fraction_stable']:.1f} %",
               f"{ev['diverged']} of {ev['episodes']}"]
        row += [_fmt(ev["metrics"][m]["median"]) for m, _ in METRICS]
        row += [f"{100 * rb['fraction_stable']:.1f} %", f"{rb['diverged']} of {rb['episodes']}",
                _fmt(rb["median_return"])]
        by_h = {m["height_m"]: m for m in p["margins"]}
        for key, passed in (("gm_db", "gm_pass"), ("pm_deg", "pm_pass")):
            for h in heights:
                m = by_h.get(h)
                flag = "" if key == "gm_db" or m is None or m["pm_reliable"] else " unreliable*"
                row.append("-" if m is None else
                           f"{_fmt(m[key], 3)}{flag} ({_fmt(m['linear'][key], 3)}) "
                           f"{'pass' if m[passed] else 'FAIL'}")
        lines.append("| " + " | ".join(row) + " |")
    lines += ["", "GM > 6 dB and PM > 45 deg pass (the paper's criteria), judged on the "
              "paper's nonlinear method; in parentheses the linear cross-check at the post-step "
              "trim. Where the two differ a lot, the loop's critical oscillation is a "
              "large-amplitude nonlinear one (docs/eval.md). *A nonlinear PM is unreliable, and "
              "the linear one decides, when its frequency was not read from an oscillating run, "
              "when it exceeds 180 deg, or when the nonlinear and linear critical delays differ "
              "by more than a factor 2:", ""]
    for name, p in report["policies"].items():
        for m in p["margins"]:
            if not m["pm_reliable"]:
                lines.append(f"- `{name}` at {m['height_m'] / 1000:g} km: {m['pm_verdict_basis']}")
    lines.append("")
    lines += ["## Figures", ""]
    for title, fname in figures:
        lines += [f"### {title}", "", f"![{title}]({fname})", ""]
    return "\n".join(lines)
