"""PNG figures in the style of the paper's (matplotlib, Agg backend)."""
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

_PANELS = [("az", "a_z [m/s^2]", 1.0), ("alpha", "alpha [deg]", 180 / math.pi),
           ("mach", "Mach", 1.0), ("delta", "fin angle [deg]", 180 / math.pi)]


def responses(path, evaluations):
    """Acceleration, alpha, Mach and fin angle of each policy (columns) on the same
    scenarios (one line each); `evaluations` maps name -> EvaluateResult with trajectories."""
    names = list(evaluations)
    fig, axes = plt.subplots(4, len(names), figsize=(4.2 * len(names), 10), squeeze=False,
                             sharex=True)
    for c, name in enumerate(names):
        for k, ep in enumerate(evaluations[name].episodes):
            st = ep.trajectory.states
            t = [s.t for s in st]
            o = ep.options
            label = f"{o.alpha0_deg:.0f} deg, M {o.mach0:.2f}, {o.h0_m / 1000:.1f} km"
            for r, (field, ylabel, f) in enumerate(_PANELS):
                line, = axes[r][c].plot(t, [getattr(s, field) * f for s in st], lw=1.2,
                                        label=label)
                if field == "az":
                    axes[r][c].plot(t, [s.az_ref for s in st], ls="--", lw=0.8,
                                    color=line.get_color())
                axes[r][c].set_ylabel(ylabel)
        axes[0][c].set_title(name)
        axes[0][c].legend(fontsize=7)
        axes[-1][c].set_xlabel("t [s]")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    fig.suptitle("Responses on random scenarios (dashed: shaped reference)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def uncertainty_bundle(path, name, result):
    """The response bundle under +-u aerodynamic uncertainty (Robustness samples)."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for ep in result.samples:
        st = ep.trajectory.states
        t = [s.t for s in st]
        colour = "tab:blue" if ep.metrics.stable else "tab:red"
        for ax, (field, ylabel, f) in zip(axes.flat, _PANELS):
            ax.plot(t, [getattr(s, field) * f for s in st], lw=0.6, alpha=0.5, color=colour)
            ax.set_ylabel(ylabel)
    if result.samples:
        st = result.samples[0].trajectory.states
        axes.flat[0].plot([s.t for s in st], [s.az_ref for s in st], "k--", lw=1.0,
                          label="shaped reference")
        axes.flat[0].legend(fontsize=8)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"{name}: {len(result.samples)} samples, coefficients x U[1 - "
                 f"{result.uncertainty:g}, 1 + {result.uncertainty:g}] (red: unstable)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def margin_responses(path, name, result):
    """a_z at the critical gain (top) and the critical delay (bottom), per height,
    beside the nominal response."""
    hs = list(result.heights)
    fig, axes = plt.subplots(2, len(hs), figsize=(4.5 * len(hs), 6.5), squeeze=False)
    for c, h in enumerate(hs):
        for r, (resp, what) in enumerate(((h.gain_response, f"k = {h.critical_gain:.3g} "
                                           f"(GM {h.gm_db:.1f} dB)"),
                                          (h.delay_response, f"dt = {1e3 * h.critical_delay_s:.1f}"
                                           f" ms at {h.oscillation_hz:.2f} Hz (PM {h.pm_deg:.1f}"
                                           " deg)"))):
            ax = axes[r][c]
            ax.plot(h.nominal_response.t, h.nominal_response.az, color="0.6", lw=1.0,
                    label="nominal")
            if len(resp.t):
                ax.plot(resp.t, resp.az, lw=1.0, label=what)
            ax.set_title(f"h = {h.height_m / 1000:g} km", fontsize=10)
            ax.set_ylabel("a_z [m/s^2]")
            ax.set_xlabel("t [s]")
            lo = min(h.nominal_response.az) if len(h.nominal_response.az) else -50
            ax.set_ylim(min(-50.0, lo - 20), 250.0)
            ax.legend(fontsize=7, loc="lower right")
            ax.grid(alpha=0.3)
    fig.suptitle(f"{name}: just-unstable responses of the margin search (top: gain, "
                 "bottom: delay)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def metric_table(path, report, metrics):
    """Every policy against every metric (medians), as a table image."""
    names = list(report["policies"])
    cols = ["stable"] + [h for _, h in metrics] + ["robust stable", "min GM [dB]", "min PM [deg]"]
    cells = []
    for n in names:
        p = report["policies"][n]
        row = [f"{100 * p['evaluate']['fraction_stable']:.1f} %"]
        for m, _ in metrics:
            v = p["evaluate"]["metrics"][m]["median"]
            row.append("never" if v is None else f"{v:.3g}")
        row.append(f"{100 * p['robustness']['fraction_stable']:.1f} %")
        for key in ("gm_db", "pm_deg"):
            vals = [m[key] for m in p["margins"]]
            row.append("-" if not vals else
                       ("inf" if any(v is None for v in vals) and all(v is None for v in vals)
                        else f"{min(v for v in vals if v is not None):.3g}"))
        cells.append(row)
    fig, ax = plt.subplots(figsize=(1.4 * len(cols) + 2, 0.5 * len(names) + 1.2))
    ax.axis("off")
    table = ax.table(cellText=cells, rowLabels=names, colLabels=cols, loc="center")
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    table.scale(1, 1.5)
    ax.set_title("Medians over the envelope starts; margins: the smallest over the heights")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
