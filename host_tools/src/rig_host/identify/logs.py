"""Measurements from logs of runs, in the formats the rig writes: a manifest names each log
and its conditions, and the same extraction a lab would apply turns it into targets.

Manifest (TOML), one table per run:

    [[run]]
    log = "sweep_up.csv"    # runner CSV, LCM log (rig bridge + lcm-logger) or candump log
    format = "csv"          # csv | lcm | candump (default: from the extension; .log = candump)
    dbc = "firmware/rig.dbc"  # candump only (default: the project's DBC)
    kind = "sweep"          # sweep (stepped, steady dwells) | ramp | release
    config = "sma"          # steel | sma
    temp_degc = 30          # chamber air = spring temperature of the run [degC]
    modes = [1, 2, 3, 4]    # sweep/ramp: the modes to read (default all found)
    release_amps_deg = [0.2, 0.5, 0.9]  # release: where to read the trend (default: 3 points
                                        # spread over the measured range)
    amp_tol_pct = 10        # optional weights: peaks (defaults: the twin's goal) ...
    f_tol_hz = 0.15         # ... and release frequency (default 0.05 Hz)
    zeta_tol_rel = 0.1      # release damping, relative to the value
    ramp_hz = "0:20:25"     # ramp: F0:F1:SECONDS as run (the twin repeats it)

Paths are relative to the manifest.  Extraction (all rig_host.analysis):

* sweep: fundamental harmonic per dwell (`harmonic_vs_speed`, last window of each dwell) of
  alpha and beta; each mode's peak (mode 1 alpha, 2 beta below 10 Hz, 3 beta, 4 alpha above)
  with a parabola through the three highest points; the direction (up/down) of the log is
  the sweep the twin is compared on;
* ramp: per-revolution envelope peaks of alpha/beta (`revolution_envelope`) per mode window;
  the twin runs the same ramp in the time-domain plant;
* release: the paper's eq. 39 local fits (`release_fit`) of alpha at standstill -> damping
  ratio and frequency at the chosen amplitudes (quadratic trend through the fits).

A candump log carries the plant's PLANT_ENC_PROBE frames (encoder, probe x/y [um] at 1 kHz):
alpha/beta = probe / probe height (0.03 m), the shaft angle from the 12-bit encoder count,
the time from the frames' Tick (the plant's sample clock), not from the capture's stamps.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rig_host.identify.model import DEG, IdentifyError
from rig_host.identify.predict import mode_peaks, ramp_peaks, trend_of
from rig_host.identify.targets import AMP_TOL_PCT, F_TOL_HZ, PeakTarget, ReleaseTarget

PROBE_HEIGHT_M = 0.03  # probes above the pivot (hil_plant/README.md, sensors) [m]
ENCODER_COUNTS_REV = 2000  # quadrature counts per revolution [-]
ENCODER_WIRE_COUNTS = 4096  # the frame's 12-bit counter wraps here [-]
TICK_WRAP = 65536  # the frame's 16-bit millisecond Tick wraps here [ms]


@dataclass(frozen=True)
class RampTarget:
    """A ramp-up's envelope peak per mode (compared with the twin's time-domain ramp)."""

    config: str
    temp_c: float
    ramp_hz: tuple[float, float, float]  # F0, F1, seconds
    mode: int
    amp_deg: float
    f_hz: float
    amp_tol_pct: float = AMP_TOL_PCT
    f_tol_hz: float = F_TOL_HZ
    source: str = ""

    @property
    def fitted(self) -> bool:
        return True

    def label(self) -> str:
        return f"{self.config} {self.temp_c:g} degC ramp mode {self.mode}"


def read_candump_run(path: Path, dbc: Path | None) -> Any:
    """RunData (t_s, theta_rad, speed_hz, alpha_rad, beta_rad) from a CAN log (candump,
    .asc, .blf, .trc: python-can's readers, rig_host.export)."""
    from rig_host import protocol
    from rig_host.export import read_can_frames
    from rig_host.logio import RunData

    db = protocol.load_dbc(dbc)
    msg = db.get_message_by_name("PLANT_ENC_PROBE")

    t, enc, px, py = [], [], [], []
    bad = 0
    issues: list[str] = []
    for frame in read_can_frames(path, issues):
        if frame.arbitration_id != msg.frame_id:
            continue
        data = bytes(frame.data)
        if len(data) != 8 or not protocol.crc_ok(msg.frame_id, data):
            bad += 1
            continue
        sig = msg.decode(data, decode_choices=False)
        t.append(float(sig["Tick"]))
        enc.append(int(sig["EncoderCount"]))
        px.append(float(sig["ProbeX"]))
        py.append(float(sig["ProbeY"]))
    if len(t) < 10:
        raise IdentifyError(f"{path}: {len(t)} PLANT_ENC_PROBE frames (need a run's worth)")
    # The plant's own sample time, the frames' 16-bit millisecond Tick unwrapped, not the
    # capture's time stamps: in a lockstep HIL run the plant advances slower than the wall
    # clock (the candump stamps would stretch every frequency by sim/wall); on a real-time
    # rig the two agree. A repeated tick (a frame sent twice) is dropped.
    ticks = np.unwrap(np.array(t), period=TICK_WRAP)
    keep = np.concatenate(([True], np.diff(ticks) > 0))
    if not np.all(keep):
        issues.append(
            f"{path}: {int(np.count_nonzero(~keep))} PLANT_ENC_PROBE frames with a "
            "repeated or earlier Tick skipped"
        )
    tt = (ticks[keep] - ticks[0]) * 1e-3
    enc, px, py = [np.array(v)[keep] for v in (enc, px, py)]
    counts = np.unwrap(np.array(enc, dtype=float), period=ENCODER_WIRE_COUNTS)
    theta = counts * (2 * math.pi / ENCODER_COUNTS_REV)
    dt = np.gradient(tt)
    speed = np.gradient(theta) / np.where(dt > 0, dt, 1e-3) / (2 * math.pi)
    cols = {
        "t_s": tt,
        "theta_rad": theta,
        "speed_hz": speed,
        "alpha_rad": np.array(px) * 1e-6 / PROBE_HEIGHT_M,
        "beta_rad": np.array(py) * 1e-6 / PROBE_HEIGHT_M,
    }
    if bad:
        issues.append(f"{path}: {bad} PLANT_ENC_PROBE frames with a bad CRC or DLC skipped")
    return RunData(path, cols, issues=issues)


def load_log(path: Path, fmt: str, dbc: Path | None) -> Any:
    from rig_host.logio import read_csv, read_lcm_log, run_from_lcm

    if fmt == "csv":
        return read_csv(path)
    if fmt == "lcm":
        return run_from_lcm(read_lcm_log(path))
    if fmt == "candump":
        return read_candump_run(path, dbc)
    raise IdentifyError(f"{path}: format must be csv, lcm or candump, not {fmt!r}")


def sweep_peaks(run: Any) -> tuple[str, dict[int, tuple[float, float]]]:
    """(direction, mode -> (amp [deg], f [Hz])) of a stepped sweep log."""
    from rig_host.analysis import harmonic_vs_speed

    t, th = run.get("t_s"), run.get("theta_rad")
    pts = {s: harmonic_vs_speed(t, th, run.get(f"{s}_rad")) for s in ("alpha", "beta")}
    fa = np.array([p.speed_hz for p in pts["alpha"]])
    if len(fa) < 5:
        raise IdentifyError(f"{run.source}: {len(fa)} dwells found (not a stepped sweep?)")
    amps = {
        "alpha_deg": np.array([p.amplitude for p in pts["alpha"]]) / DEG,
        "beta_deg": np.array([p.amplitude for p in pts["beta"]]) / DEG,
    }
    if len(amps["beta_deg"]) != len(fa):
        raise IdentifyError(f"{run.source}: alpha and beta dwells differ")
    direction = "up" if fa[-1] > fa[0] else "down"
    return direction, mode_peaks(fa, amps)


def release_points(run: Any) -> Any:
    from rig_host.analysis import release_fit

    t, a = run.get("t_s"), run.get("alpha_rad")
    if "speed_hz" in run.columns and np.max(np.abs(run.get("speed_hz"))) > 0.2:
        raise IdentifyError(f"{run.source}: the shaft turns: not a release test at standstill")
    return trend_of(release_fit(t, a))


def _entry(run: dict[str, Any], key: str, kind: type, where: str, default: Any = None) -> Any:
    if key not in run:
        if default is None:
            raise IdentifyError(f"{where}: missing '{key}'")
        return default
    v = run[key]
    if kind is float and isinstance(v, int | float) and not isinstance(v, bool):
        return float(v)
    if not isinstance(v, kind):
        raise IdentifyError(f"{where}: '{key}' must be {kind.__name__}, not {v!r}")
    return v


def targets_from_manifest(manifest: Path, out_dir: Path | None = None) -> list[Any]:
    """Targets from every run of a manifest (and, with out_dir, the extracted tables)."""
    try:
        doc = tomllib.loads(manifest.read_text())
    except OSError as exc:
        raise IdentifyError(f"{manifest}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise IdentifyError(f"{manifest}: not TOML: {exc}") from None
    runs = doc.get("run")
    if not isinstance(runs, list) or not runs:
        raise IdentifyError(f"{manifest}: no [[run]] tables")
    out: list[Any] = []
    for k, run in enumerate(runs, 1):
        where = f"{manifest}: run {k}"
        if not isinstance(run, dict):
            raise IdentifyError(f"{where}: not a table")
        log = manifest.parent / _entry(run, "log", str, where)
        fmt = run.get("format") or (
            "csv" if log.suffix == ".csv" else "candump" if log.suffix == ".log" else "lcm"
        )
        dbc = manifest.parent / run["dbc"] if "dbc" in run else None
        kind = _entry(run, "kind", str, where)
        config = _entry(run, "config", str, where)
        if config not in ("steel", "sma"):
            raise IdentifyError(f"{where}: config must be steel or sma")
        temp = _entry(run, "temp_degc", float, where)
        amp_tol = _entry(run, "amp_tol_pct", float, where, AMP_TOL_PCT)
        f_tol = _entry(run, "f_tol_hz", float, where, F_TOL_HZ)
        modes = _entry(run, "modes", list, where, [1, 2, 3, 4])
        data = load_log(log, fmt, dbc)
        src = f"{log.name} ({fmt} {kind})"
        if kind == "sweep":
            direction, peaks = sweep_peaks(data)
            out += [PeakTarget(config, temp, m, a, f, direction, amp_tol, f_tol, src)
                    for m, (a, f) in sorted(peaks.items()) if m in modes]  # fmt: skip
        elif kind == "ramp":
            spec = _entry(run, "ramp_hz", str, where)
            try:
                ramp = tuple(float(v) for v in spec.split(":"))
            except ValueError:
                raise IdentifyError(f"{where}: ramp_hz must be F0:F1:SECONDS") from None
            if len(ramp) != 3 or not ramp[2] > 0:
                raise IdentifyError(f"{where}: ramp_hz must be F0:F1:SECONDS")
            peaks = ramp_peaks(data.get("t_s"), data.get("theta_rad"), data.get("alpha_rad"),
                               data.get("beta_rad"), data.get("speed_hz"))  # fmt: skip
            out += [RampTarget(config, temp, ramp, m, a, f, amp_tol, f_tol, src)  # type: ignore[arg-type]
                    for m, (a, f) in sorted(peaks.items()) if m in modes]  # fmt: skip
        elif kind == "release":
            tr = release_points(data)
            if len(tr.amp_deg) < 4:
                raise IdentifyError(f"{where}: {len(tr.amp_deg)} release fits (need 4)")
            lo, hi = float(np.min(tr.amp_deg)), float(np.max(tr.amp_deg))
            default = [lo + (hi - lo) * w for w in (0.15, 0.5, 0.85)]
            amps = [float(a) for a in run.get("release_amps_deg", default)]
            zeta_rel = _entry(run, "zeta_tol_rel", float, where, 0.1)  # of the value [-]
            f_tol_rel = _entry(run, "f_tol_hz", float, where, 0.05)
            for a in amps:
                z = 100.0 * tr.at(a, "zeta")
                f = tr.at(a, "f")
                out.append(ReleaseTarget(config, temp, "zeta_pct", a, z, zeta_rel * z, source=src))
                out.append(ReleaseTarget(config, temp, "f_hz", a, f, f_tol_rel, source=src))
        else:
            raise IdentifyError(f"{where}: kind must be sweep, ramp or release, not {kind!r}")
    if out_dir is not None:
        from rig_host.identify.targets import write_peaks, write_release

        out_dir.mkdir(parents=True, exist_ok=True)
        write_peaks(out_dir / "peaks.csv", [t for t in out if isinstance(t, PeakTarget)])
        write_release(out_dir / "release.csv", [t for t in out if isinstance(t, ReleaseTarget)])
    return out
