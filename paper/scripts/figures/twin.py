"""The rig's twin against the experiment, beside the paper's model against the experiment.

The paper's model (the builtin steel/sma sets) reproduces the paper's *simulations*; the
twin (hil_plant/configs/<config>_rig.cfg, made by `rig identify`, docs/TWIN.md) is fitted
to the *rig*: the experimental column of Table 3 and the release trends of Fig. 6. Here both
are run in the time domain -- stepped up/down sweeps of the offline plant (the twin was
fitted with the harmonic balance, so this is its confirmation) and first-mode releases --
and judged against the experiment with the twin's goal: every peak within ±10 % and
±0.15 Hz, release damping within ±15 % of the stated value, the 30 degC frequency drop
1.3 ± 0.2 Hz, steel flat within ±0.1 Hz. 50 degC was not fitted: its release damping
(≈ 5 % in the paper) is the twin's prediction.
"""

from __future__ import annotations

import math
from pathlib import Path

from campaign_runs import Run, load
from rig_host import analysis

from figures.common import Check, Context, Figure, Section, status

CASES = (("steel", 25.0), ("sma", 30.0), ("sma", 50.0), ("sma", 70.0))
SWEEP_UP = "5.5:5.9:0.1,6.0:9.0:0.05,9.1:11.9:0.2,12.0:14.5:0.05,14.6:15:0.2"
QUICK_SWEEP = "6.0:6.3:0.3"
TRUTH_COLS = ("t_s", "alpha_rad")


def _down(spec: str) -> str:
    segs = [s.split(":") for s in spec.split(",")]
    return ",".join(f"{b}:{a}:{st}" for a, b, st in reversed(segs))


def _dev(v: tuple[float, float] | None, amp: float, f: float) -> tuple[float, float]:
    """(amplitude deviation [%], frequency deviation [Hz]) from the experiment."""
    if v is None:
        return math.nan, math.nan
    return (v[0] / amp - 1) * 100, v[1] - f


def _name(config: str, temp: float) -> str:
    return f"{config}{temp:g}"


class TwinAgainstExperiment(Figure):
    key = "twin"

    def _cfg(self, config: str) -> Path | None:
        d = self.setup.twin_dir
        path = d / f"{config}_rig.cfg" if d is not None else None
        return path if path is not None and path.is_file() else None

    def _release_args(self, config: str, temp: float, cfg: Path | None) -> list[str]:
        """The first-mode release `rig identify` fits the twin on, for the twin and the
        paper's model alike: the housing displaced by the linear mode's x/alpha ratio
        (release_shape_mm_per_deg), released from where its local fits reach 1 deg."""
        from rig_host.identify.predict import (
            RELEASE_S,
            RELEASE_START_DEG,
            Tools,
            release_from_reach,
            release_shape_mm_per_deg,
        )

        build = self.setup.root / "build"
        tools = Tools(str(build / "hil_plant_sim"), str(build / "hil_plant_sma_modulus"))
        per_deg = release_shape_mm_per_deg(tools, config, temp, cfg)
        if self.setup.profile.quick:
            start = RELEASE_START_DEG
        else:
            start = release_from_reach(tools.sim, config, temp, cfg, per_deg)[0]
        dur = 3.0 if self.setup.profile.quick else RELEASE_S
        args = ["--config", config, "--temp-degc", f"{temp:g}", "--release-alpha-deg",
                f"{start:.4f}", "--release-housing-mm", f"{start * per_deg:.5f}:0",
                "--duration-s", f"{dur:g}", "--rate-hz", "1000"]  # fmt: skip
        return [*args, "--params", str(cfg)] if cfg is not None else args

    def runs(self) -> list[Run]:
        p = self.setup.profile
        up = QUICK_SWEEP if p.quick else SWEEP_UP
        out = []
        for config, temp in CASES:
            cfg = self._cfg(config)
            if cfg is None:
                continue
            for d, spec in (("up", up), ("down", _down(up))):
                args = ["--config", config, "--params", str(cfg), "--temp-degc", f"{temp:g}",
                        "--sweep-hz", spec, "--dwell-s", f"{p.sweep_dwell_s:g}",
                        "--measure-s", f"{p.sweep_measure_s:g}", "--settle-s", "2"]  # fmt: skip
                out.append(Run(f"twin_{_name(config, temp)}_{d}", "sim", args, 0.0, {}))
            for who, c in (("twin", cfg), ("paper", None)):
                out.append(Run(f"{who}_release_{_name(config, temp)}", "sim",
                               self._release_args(config, temp, c), 8.0, {}))  # fmt: skip
        return out

    # -- analysis -------------------------------------------------------------------------
    def _sweep_peaks(self, path: Path) -> dict[int, tuple[float, float]]:
        from rig_host.identify.predict import mode_peaks

        d = load(path, ("speed_hz", "alpha_amp_deg", "beta_amp_deg"))
        return mode_peaks(d["speed_hz"], {"alpha_deg": d["alpha_amp_deg"],
                                          "beta_deg": d["beta_amp_deg"]})  # fmt: skip

    def _peaks(self, ctx: Context, who: str, config: str, temp: float) -> dict[str, dict]:
        """{'up': {mode: (amp, f)}, 'down': ...} of the twin's or the paper model's sweeps."""
        out: dict[str, dict] = {}
        for d in ("up", "down"):
            if who == "twin":
                name = f"twin_{_name(config, temp)}_{d}"
                path = ctx.results[name].path if name in ctx.results else None
            else:
                hb = ctx.hb_dir
                path = hb / f"td_{config}_{temp:g}C_{d}.csv" if hb is not None else None
            if path is not None and path.exists():
                out[d] = self._sweep_peaks(path)
        return out

    @staticmethod
    def _pick(peaks: dict[str, dict], mode: int, sweep: str) -> tuple[float, float] | None:
        dirs = ("up", "down") if sweep == "max" else (sweep,)
        cands = [peaks[d][mode] for d in dirs if mode in peaks.get(d, {})]
        return max(cands) if cands else None

    def _trend(self, ctx: Context, name: str) -> object | None:
        from rig_host.identify.predict import trend_of

        if name not in ctx.results:
            return None
        d = load(ctx.results[name].path, TRUTH_COLS)
        tr = trend_of(analysis.release_fit(d["t_s"], d["alpha_rad"]))
        return tr if len(tr.amp_deg) >= 4 else None

    def analyse(self, ctx: Context) -> list[Section]:
        from rig_host.identify.targets import read_peaks, read_release

        sec = Section(
            self.key,
            "The twin against the experiment (Table 3 and Fig. 6 of the rig)",
            "The paper's rig measured Table 3's experimental peaks and Fig. 6's release trends; "
            "its model misses them by up to 44 % and 0.9 Hz.",
            "Stepped up/down sweeps (dwell per speed, fundamental over whole revolutions) and "
            "first-mode releases (eq. 39 fits) of the offline plant with the twin's configs "
            "(hil_plant/configs/*_rig.cfg, rig identify) and with the paper's model (the "
            "builtin sets; its sweeps are make paper-hb's); judged with the twin's goal.",
        )
        exp = self.setup.root / "hil_plant" / "configs" / "experiment"
        if self._cfg("sma") is None and self._cfg("steel") is None:
            sec.checks.append(Check("twin", "twin configs", "-", "hil_plant/configs/*_rig.cfg",
                                    "-", "-", "pending", "no twin configs found"))  # fmt: skip
            return [sec]
        rows = ["<table><tr><th class='l'>peak</th><th>experiment</th><th>twin</th>"
                "<th>twin dev.</th><th>paper model</th><th>model dev.</th></tr>"]  # fmt: skip
        table: list[dict[str, object]] = []
        for t in read_peaks(exp / "peaks.csv"):
            twin = self._pick(self._peaks(ctx, "twin", t.config, t.temp_c), t.mode, t.sweep)
            model = self._pick(self._peaks(ctx, "paper", t.config, t.temp_c), t.mode, t.sweep)

            da, df = _dev(twin, t.amp_deg, t.f_hz)
            ma, mf = _dev(model, t.amp_deg, t.f_hz)
            ok = abs(da) <= t.amp_tol_pct and abs(df) <= t.f_tol_hz
            quick = self.setup.profile.quick
            sec.checks.append(
                Check("twin", f"{t.label()} peak ({t.sweep} sweep)",
                      "-" if twin is None else f"{twin[0]:.3f}° @ {twin[1]:.2f} Hz",
                      f"{t.amp_deg:.2f}° @ {t.f_hz:.1f} Hz (rig)", f"{da:+.1f} %, {df:+.2f} Hz",
                      f"±{t.amp_tol_pct:g} %, ±{t.f_tol_hz:g} Hz",
                      "info" if quick else status(ok),
                      "" if model is None else f"paper model {model[0]:.3f}° @ {model[1]:.2f} "
                      f"Hz ({ma:+.1f} %, {mf:+.2f} Hz)")
            )  # fmt: skip
            fmt = lambda v: "-" if v is None else f"{v[0]:.3f}° @ {v[1]:.2f} Hz"  # noqa: E731
            rows.append(
                f"<tr><td class='l'>{t.label()}</td><td>{t.amp_deg:.2f}° @ {t.f_hz:.1f} Hz</td>"
                f"<td>{fmt(twin)}</td><td>{da:+.1f} %, {df:+.2f} Hz</td><td>{fmt(model)}</td>"
                f"<td>{ma:+.1f} %, {mf:+.2f} Hz</td></tr>"
            )
            table.append({"target": t.label(), "experiment": [t.amp_deg, t.f_hz],
                          "twin": twin, "paper_model": model})  # fmt: skip
        rows.append("</table>")
        sec.html.append("".join(rows))
        for r in read_release(exp / "release.csv"):
            name = _name(r.config, r.temp_c)
            vals = {}
            for who in ("twin", "paper"):
                tr = self._trend(ctx, f"{who}_release_{name}")
                if tr is None:
                    vals[who] = math.nan
                elif r.quantity == "zeta_pct":
                    vals[who] = 100 * tr.at(r.amp_deg, "zeta")  # type: ignore[attr-defined]
                elif r.quantity == "f_hz":
                    vals[who] = tr.at(r.amp_deg, "f")  # type: ignore[attr-defined]
                else:
                    vals[who] = tr.at(r.amp_ref_deg, "f") - tr.at(r.amp_deg, "f")  # type: ignore[attr-defined]
            unit = "%" if r.quantity == "zeta_pct" else "Hz"
            ok = abs(vals["twin"] - r.value) <= r.tolerance
            st = "info" if self.setup.profile.quick or not r.fitted else status(ok)
            sec.checks.append(
                Check("twin", r.label() + ("" if r.fitted else " (prediction, not fitted)"),
                      f"{vals['twin']:.2f} {unit}", f"{r.value:g} {unit} (rig, {r.source})",
                      f"{vals['twin'] - r.value:+.2f} {unit}", f"±{r.tolerance:g} {unit}", st,
                      f"paper model {vals['paper']:.2f} {unit}")
            )  # fmt: skip
            table.append({"target": r.label(), "experiment": r.value, "twin": vals["twin"],
                          "paper_model": vals["paper"]})  # fmt: skip
        sec.data["rows"] = table
        return [sec]
