"""Bit-for-bit regression digests of every built-in scene.

Each case compiles a built-in scene at a coarse resolution, takes a fixed number of steps
(every effect the scene asks for runs: buffers, gates, sinks, probes, thin plates), then one
more force sweep, and hashes the exact bytes of the particle store, the time, and the
series row the effects sample.  A refactor must leave every digest as it is; a change that
is meant to alter the arithmetic updates ``DIGESTS`` on purpose, and its commit says why:

    python tests/test_regression.py      # prints the table of current digests

The digests are those of x86-64 Linux with gfortran, for a build of any instruction set
(meson option ``cpu``: native with AVX-512, x86-64-v3 and the compiler's default target give
the same digests, since no multiply-add is fused, ``-ffp-contract=off``); they do not depend
on the thread count (the pair loops write only to particle i and every sum runs in an order
fixed by the cell list).
"""

from __future__ import annotations

import hashlib
import sys

import numpy as np
import pytest

import weirsph

#: case -> (scene, overrides, steps)
CASES = {
    "hydrostatic_tank": ("hydrostatic_tank", {"resolution": 20}, 200),
    "hydrostatic_tank_uncorrected": ("hydrostatic_tank", {"resolution": 20, "hydrostatic_correction": False,
                                                          "wall_repulsion": False}, 200),
    "dam_break": ("dam_break", {"resolution": 20}, 200),
    "dam_break_symplectic": ("dam_break", {"resolution": 20, "integrator": "symplectic"}, 200),
    "tank_with_step": ("tank_with_step", {"resolution": 20}, 200),
    "open_channel": ("open_channel", {"resolution": 20}, 200),
    "draining_tank": ("draining_tank", {"resolution": 20}, 200),
    "weir_gate": ("weir_gate", {"resolution": 20}, 200),
    "sharp_crested_weir": ("sharp_crested_weir", {"resolution": 20}, 200),
    "hydraulic_jump": ("hydraulic_jump", {"resolution": 3}, 200),
    "dam_break_ritter": ("dam_break_ritter", {"resolution": 10}, 200),
    "dam_break_stoker": ("dam_break_stoker", {"resolution": 10}, 200),
    "sluice_gate": ("sluice_gate", {"resolution": 5}, 200),
    "broad_crested_weir": ("broad_crested_weir", {"resolution": 5}, 200),
    "sloped_tank": ("sloped_tank", {"resolution": 20}, 200),
    "ogee_spillway": ("ogee_spillway", {"resolution": 10}, 200),
    "bevelled_weir": ("bevelled_weir", {"resolution": 20}, 200),
}

#: sha256 (first 16 hex digits) of each case's state, recorded with commit 82190be's code;
#: sharp_crested_weir updated when the nappe probe moved to the free-surface estimator
#: (analysis/free_surface.py), gained its pool probe and averaged q_up and q_out over reaches,
#: and stopped counting a solid as water under the lower nappe: its store and every other
#: series are bitwise those of before; open_channel and sharp_crested_weir updated when the
#: inflow buffer gained its ``inflow_returned`` series (fluid flowing back over the threshold
#: is deleted): no particle flows back in these cases, their stores are bitwise unchanged;
#: hydraulic_jump (a tailwater outflow), dam_break_ritter, dam_break_stoker and sluice_gate
#: added with their scenes; broad_crested_weir added with its scene; hydraulic_jump updated
#: when its scene's tailwater became absorbing and began to hold the jump (outflow.absorbing,
#: outflow.hold_jump_at): the solver's arithmetic is unchanged, every other digest is as it was;
#: sloped_tank added with its scene, the first built-in one with a polygon wall (the
#: boundary-following dummies and the water's row along them): every other digest unchanged;
#: ogee_spillway added with its scene (a wall of shape "ogee" with open boundaries) and
#: bevelled_weir with its (a plate with a bevel, a polygon solid): every other digest unchanged;
#: every digest updated when the store began to be re-ordered by cell every 25 steps
#: (cell_order_interval): the digest hashes the rows in store order, which the re-ordering
#: changes, and the sums after it run in the new order (the same physics to rounding:
#: tests/test_cell_order.py); with cell_order_interval = 0 every earlier digest comes back;
#: every digest updated when the fluid rates' neighbour walk went to blocks of eight
#: candidates with eight partial sums a quantity (fortran/neighbour_blocks.f90): each sum
#: adds the same terms in another order (the same physics to rounding: tests/test_sums.py,
#: tests/test_integrators.py against the NumPy reference), and gauss_exp rounds 64 s^2 to its
#: table index by ties to even (only an exact tie, 64 s^2 = m + 1/2, is affected); and again
#: when the cells of the neighbour search became half the support (5 x 5 cells walked):
#: every walk visits the same neighbours, the blocks of the fluid rates fall differently
DIGESTS = {
    "bevelled_weir": "8912795eb9264391",
    "broad_crested_weir": "b39225003f66942b",
    "dam_break": "e8c5ee383a8e6c53",
    "dam_break_ritter": "8318c23437e05572",
    "dam_break_stoker": "3dfca52822948c1c",
    "dam_break_symplectic": "860f922e38a8cf06",
    "draining_tank": "8f22f1614301b3b1",
    "hydraulic_jump": "87fe9acbfa796a87",
    "hydrostatic_tank": "d02ffdbf54851696",
    "hydrostatic_tank_uncorrected": "e0be1d356dda604e",
    "ogee_spillway": "0559a5603434fcc3",
    "open_channel": "54fe327f7afebd8d",
    "sharp_crested_weir": "91027866a7f1b131",
    "sloped_tank": "0bff59ac62cf1a50",
    "sluice_gate": "b182c150d93fe5cb",
    "tank_with_step": "d019452f9fb57df3",
    "weir_gate": "0bdb247810455aee",
}


def state_digest(case: str) -> str:
    """Digest of the store, time and sampled series after the case's steps and one sweep."""
    name, overrides, steps = CASES[case]
    scene = weirsph.load_scene(name, **overrides)
    sim = weirsph.Simulation(weirsph.compile_scene(scene))
    for _ in range(steps):
        sim.step(1.0)
    row = sim.sample(sim.last_dt)
    sim.sweep()
    s = sim.store
    n = s.n
    h = hashlib.sha256()
    h.update(np.float64(sim.t).tobytes())
    h.update(np.int64(n).tobytes())
    for arr in (s.state[:n], s.rates[:n], s.aux[:n], s.m[:n], s.kind[:n], s.face[:n]):
        h.update(np.ascontiguousarray(arr).tobytes())
    for key in sorted(row):
        h.update(key.encode())
        h.update(np.ascontiguousarray(np.asarray(row[key], dtype=np.float64)).tobytes())
    return h.hexdigest()[:16]


#: digests with the store never re-ordered (cell_order_interval = 0), so the path without the
#: re-ordering is guarded bit for bit as well
UNORDERED = {"hydrostatic_tank": "d6293154e6a68fa6", "sharp_crested_weir": "65a559ae659f14ff",
             "ogee_spillway": "f9bca2eaf69700a5"}


@pytest.mark.parametrize("case", sorted(UNORDERED))
def test_state_digest_without_re_ordering(case, monkeypatch):
    name, overrides, steps = CASES[case]
    monkeypatch.setitem(CASES, case, (name, {**overrides, "cell_order_interval": 0}, steps))
    assert state_digest(case) == UNORDERED[case]


@pytest.mark.parametrize("case", sorted(CASES))
def test_state_digest_unchanged(case):
    assert case in DIGESTS, f"no digest recorded for {case}: run python {__file__}"
    assert state_digest(case) == DIGESTS[case]


if __name__ == "__main__":
    cases = sys.argv[1:] or sorted(CASES)
    for case in cases:
        print(f'    "{case}": "{state_digest(case)}",', flush=True)
