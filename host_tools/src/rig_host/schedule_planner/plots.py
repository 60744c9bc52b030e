"""The planner's figure."""

from __future__ import annotations

from pathlib import Path

from rig_host.schedule_planner.plan import Plan
from rig_host.schedule_planner.responses import ResponseSet
from rig_host.schedule_planner.search import evaluate_ramp


def plot_plan(plan: Plan, responses: ResponseSet, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = 4 if plan.sil is not None else 3
    fig, axes = plt.subplots(n, 1, figsize=(8, 3 * n), sharex=True)
    for k, t in enumerate(responses.temps_degc):
        axes[0].plot(responses.speed_hz, responses.amp_deg[k], lw=1, label=f"{t:g} degC")
    axes[0].set_ylabel("HB envelope [deg]")
    axes[0].legend(fontsize=7)
    ev = plan.evaluation
    axes[1].plot(ev.speed_hz, ev.setpoint_degc, "k-", label="set-point (ramp table)")
    axes[1].plot(ev.speed_hz, ev.air_degc, "b-", lw=1, label="air (model)")
    axes[1].plot(ev.speed_hz, ev.spring_degc, "r-", lw=1, label="spring (model)")
    if ev.magnet_degc is not None:
        axes[1].plot(ev.speed_hz, ev.magnet_degc, "m-", lw=1, label="magnets (model)")
    axes[1].plot(ev.speed_hz, plan.steady.at(ev.speed_hz), "k:", label="steady-state table")
    axes[1].set_ylabel("temperature [degC]")
    axes[1].legend(fontsize=7)
    axes[2].plot(ev.speed_hz, ev.envelope_deg, "k-", lw=1.5, label="scheduled")
    for t in plan.levels:
        e = evaluate_ramp(t, plan.ramp, responses, plan.thermal)
        axes[2].plot(e.speed_hz, e.envelope_deg, lw=0.8, label=f"constant {t:g} degC")
    axes[2].set_ylabel("model envelope [deg]")
    axes[2].legend(fontsize=7)
    r = plan.ramp
    title = (
        f"ramp {r.f0_hz:g}->{r.f1_hz:g} Hz in {r.duration_s:g} s; model: "
        f"{ev.max_envelope_deg:.3f} deg, {plan.margin_pct:.1f} % below its best constant"
    )
    if plan.sil is not None:
        s = plan.sil
        axes[3].plot(s.scheduled.speed_hz, s.scheduled.envelope_deg, "k-", lw=1.5,
                     label="scheduled")  # fmt: skip
        for t, res in s.constant.items():
            axes[3].plot(res.speed_hz, res.envelope_deg, lw=0.8, label=f"constant {t:g} degC")
        axes[3].set_ylabel("rig_sil envelope [deg]")
        axes[3].legend(fontsize=7)
        bt, bd = s.best_constant
        title += (
            f"\nrig_sil: {s.scheduled.max_deg:.3f} deg vs {bd:.3f} deg at {bt:g} degC "
            f"({s.margin_pct:.1f} % below)"
        )
    axes[-1].set_xlabel("speed [Hz]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
