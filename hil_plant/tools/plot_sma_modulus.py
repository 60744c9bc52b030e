"""Plot the SMA spring law's complex modulus (the paper's Fig. 3) and its force loops.

  build/hil_plant_sma_modulus --out table.csv --loops-out loops.csv
  .venv/bin/python hil_plant/tools/plot_sma_modulus.py table.csv loops.csv out.png

Top row: mean force Fs0, storage stiffness ks and loss factor eta against the amplitude, one
line per temperature and frequency. Bottom row: force-deflection loops at each temperature.
"""

from __future__ import annotations

import argparse
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("table", help="CSV from hil_plant_sma_modulus --out")
    ap.add_argument("loops", help="CSV from hil_plant_sma_modulus --loops-out")
    ap.add_argument("png", help="output image")
    args = ap.parse_args()
    t = np.genfromtxt(args.table, delimiter=",", names=True)
    lo = np.genfromtxt(args.loops, delimiter=",", names=True)
    temps = sorted(set(t["temp_c"].tolist()))
    fig, ax = plt.subplots(2, 3, figsize=(13, 7.5))
    for T in temps:
        for f in sorted(set(t["freq_hz"].tolist())):
            m = (t["temp_c"] == T) & (t["freq_hz"] == f)
            label = f"{T:.0f} degC, {f:.0f} Hz"
            ax[0, 0].plot(t["amp_mm"][m], t["Fs0_N"][m], "o-", label=label)
            ax[0, 1].plot(t["amp_mm"][m], t["ks_N_mm"][m], "o-", label=label)
            ax[0, 2].plot(t["amp_mm"][m], 100 * t["eta"][m], "o-", label=label)
    for a, title in zip(ax[0], ("Fs0 [N]", "ks [N/mm]", "eta [%]"), strict=True):
        a.set_xlabel("amplitude A [mm]")
        a.set_title(title)
        a.grid(True)
    ax[0, 2].legend(fontsize=6)
    for a, T in zip(ax[1], temps[:3], strict=False):
        for A in sorted(set(lo["amp_mm"].tolist())):
            m = (lo["temp_c"] == T) & (lo["amp_mm"] == A)
            a.plot(lo["u_mm"][m], lo["force_N"][m], label=f"A = {A:g} mm")
        a.set_title(f"force loops at {T:.0f} degC")
        a.set_xlabel("deflection u [mm]")
        a.set_ylabel("tension N [N]")
        a.grid(True)
    ax[1, 0].legend(fontsize=6)
    fig.suptitle("hil_plant reduced SMA law: complex modulus at u0 = 6 mm (cf. paper Fig. 3)")
    fig.tight_layout()
    fig.savefig(args.png, dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
