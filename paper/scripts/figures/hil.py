# ruff: noqa: RUF001  (greek letters, degree signs and dashes in report text)
"""One ramp-up over the HIL rig against the same scenario in rig_sil."""

from __future__ import annotations

from pathlib import Path

from campaign_runs import Run
from rig_host import analysis, demo, logio, plots

from figures.common import (
    Check,
    Context,
    Figure,
    Profile,
    Section,
    analyse_ramp,
    fmt_pct,
    mode_amp_deg,
    reference_hz,
    status,
)

# ---------------------------------------------------------------- HIL -----


class HilRamp(Figure):
    """One ramp-up over the HIL rig (scripts/hil/run --rig: plant node, controller on
    SocketCAN, bridge, loggers), against the same scenario in rig_sil."""

    key = "hil"

    def runs(self) -> list[Run]:
        s = self.setup
        return self._runs(s.profile, s.root, s.hil_requested, s.hil_run_dir)

    def analyse(self, ctx: Context) -> list[Section]:
        s = self.setup
        return [self._analyse(ctx, s.root, s.hil_run_dir)]

    SCENARIO = "scenarios/demo_ramp_sma30.toml"

    def _runs(self, p: Profile, root: Path, requested: bool, run_dir: str) -> list[Run]:
        # the scenario: clear faults, set-point 30 degC, dwell 2 s, ramp 0->20 Hz in 25 s
        out = [
            Run(
                "hil_sil_twin",
                "sil",
                [
                    "--config",
                    "sma",
                    "--temp-degc",
                    "30",
                    "--at",
                    "0:chambers:30:30",
                    "--at",
                    "2:run:20:0.8",
                    "--duration-s",
                    "28",
                    "--rate-hz",
                    "1000",
                ],
                28,
            )
        ]
        if p.quick and not requested:
            return []
        if requested:
            out.append(
                Run(
                    "hil_sma30",
                    "cmd",
                    [
                        str(root / "scripts/hil/run"),
                        "--rig",
                        "--quiet",
                        "--run",
                        run_dir,
                        "--config",
                        "sma",
                        "--temp-degc",
                        "30",
                        "--mode",
                        "lockstep",
                        "--scenario",
                        self.SCENARIO,
                        "--bridge-max-rate-hz",  # as the demo: the ramp's figures come
                        f"{demo.DEMO_BRIDGE_MAX_RATE_HZ:g}",  # from PLANT_TRUTH
                    ],
                    28,
                )
            )
        return out

    def _analyse(self, ctx: Context, root: Path, run_dir: str) -> Section:
        sec = Section(
            self.key,
            "Over HIL — ramp-up 0→20 Hz in 25 s, SMA 30 °C, on SocketCAN",
            "(A representative subset of the campaign over the real bus.)",
            f"scripts/hil/run --rig with {self.SCENARIO} (plant node, controller firmware "
            "rig_ctrl, bridge and loggers on vcan, lockstep), analysed from its LCM log, "
            "against the same scenario in rig_sil; tolerance 5 % per peak.",
        )
        if not ctx.hil_requested:
            sec.checks.append(
                Check(
                    "HIL",
                    "ramp-up over HIL",
                    "not run (make paper runs it unless PAPER_HIL=0; campaign.py --hil)",
                    "SIL twin",
                    "–",
                    "± 5 %",
                    "pending",
                    "about 3 min in the TCG VM at 0.16× real time",
                )
            )
            return sec
        log = root / "out" / run_dir / "run.lcmlog"
        if not log.exists():
            sec.checks.append(
                Check("HIL", "ramp-up over HIL", f"{log} missing", "–", "–", "–", "fail")
            )
            return sec
        twin, _ = analyse_ramp(ctx.csv("hil_sil_twin"), "sma30", "SIL")
        data = logio.load_run(log)
        data.meta.setdefault("config", "sma")
        data.meta.setdefault("temp_c", "30")
        hil = analysis.analyze(data, label="HIL", reference_hz=reference_hz("sma30"))
        for m in (1, 2, 3, 4):
            a, b = mode_amp_deg(hil, m), mode_amp_deg(twin, m)
            if a is None or b is None:
                sec.checks.append(
                    Check("HIL", f"peak {m}", "missing", "SIL twin", "–", "–", "fail")
                )
                continue
            dev = 100 * (a / b - 1)
            sec.checks.append(
                Check(
                    "HIL",
                    f"peak {m} over CAN vs SIL",
                    f"{a:.3f}°",
                    f"{b:.3f}° (SIL)",
                    fmt_pct(dev),
                    "± 5 %",
                    status(abs(dev) <= 5.0),
                )
            )
        sec.figures.append(
            plots.envelope_figure(
                [("sma30", "HIL", hil), ("sil", "SIL", twin)], ctx.out / "hil_ramp.png"
            )
        )
        if data.issues:
            sec.html.append("<p class='issues'>" + "; ".join(data.issues[:10]) + "</p>")
        return sec
