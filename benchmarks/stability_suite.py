"""The stability suite's figures (tests/test_stability.py): per hard case the particles,
steps, max |rho/rho0 - 1|, energy change and wall time, and the case meant to fail.

    python benchmarks/stability_suite.py            # the short cases of the default suite
    python benchmarks/stability_suite.py --long     # the long ones (tests marked slow)
    python benchmarks/stability_suite.py --set effects.mdbc=true   # every case with a key set
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import weirsph  # noqa: E402
from weirsph.cli import _study_overrides  # noqa: E402
from test_stability import SHORT, assert_stable, dam_break_on_a_thin_plate  # noqa: E402

LONG = {
    "tank_t100": lambda: weirsph.load_scene("hydrostatic_tank"),
    "dam_break": lambda: weirsph.load_scene("dam_break"),
    "weir_gate": lambda: weirsph.load_scene("weir_gate"),
    "weir_to_steady": lambda: weirsph.load_scene("sharp_crested_weir", resolution=20),
    "thin_plate_struck": lambda: dam_break_on_a_thin_plate(resolution=30, t_end=2.0),
}
MEANT_TO_FAIL = {
    "tank_uncorrected": lambda t_end: weirsph.load_scene("hydrostatic_tank", hydrostatic_correction=False,
                                                         **({"t_end": t_end} if t_end else {})),
}


def energy_change(r) -> float:
    f0 = r.frame(0)
    w = f0.kind == 0
    g = math.hypot(r.parameters["gx"], r.parameters["gz"])
    ref = g * r.parameters["rho0"] * r.parameters["dx"] ** 2 * np.sum(f0.z[w] - f0.z[w].min())
    e = r.series["E_pot"] + r.series["E_kin"]
    return float((e[-1] - e[0]) / ref)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--long", action="store_true")
    ap.add_argument("--out", default="runs/stability")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a scene key set in every case as 'weirsph run --set' sets it (repeatable)")
    a = ap.parse_args()
    overrides = dict(_study_overrides(a.set))

    def scene_of(sc):
        """The case's scene with the --set keys, validated again."""
        return weirsph.load_scene(sc.data, **overrides) if overrides else sc

    cases = LONG if a.long else SHORT
    print("| case | particles | steps | max abs(rho/rho0 - 1) | energy change (of initial E_pot above the lowest particle) | wall [s] | result |")
    print("|---|---|---|---|---|---|---|")
    for name, make in cases.items():
        t0 = time.perf_counter()
        r = weirsph.run(scene_of(make()), out=f"{a.out}/{name}", quiet=True, overwrite=True)
        wall = time.perf_counter() - t0
        try:
            assert_stable(r)
            verdict = "stable"
        except AssertionError as e:
            verdict = f"FAILED: {e}"
        s = r.series
        print(f"| {name} | {int(s['n_total'][-1]):,} | {int(s['step'][-1]):,} | {100 * s['max_drho'].max():.2f} % | "
              f"{100 * energy_change(r):+.3f} % | {wall:.0f} | {verdict} |", flush=True)
    for name, make in MEANT_TO_FAIL.items():
        t0 = time.perf_counter()
        try:
            weirsph.run(scene_of(make(None if a.long else 6.0)), out=f"{a.out}/{name}", quiet=True, overwrite=True)
            verdict = "not stopped"
        except weirsph.InstabilityError as e:
            verdict = f"stopped: {e}".split("; frames")[0]
        wall = time.perf_counter() - t0
        r = weirsph.Result(f"{a.out}/{name}")
        s = r.series
        print(f"| {name} (meant to fail) | {int(s['n_total'][-1]):,} | {int(s['step'][-1]):,} | "
              f"{100 * s['max_drho'].max():.2f} % | {100 * energy_change(r):+.3f} % | {wall:.0f} | {verdict} |", flush=True)


if __name__ == "__main__":
    main()
