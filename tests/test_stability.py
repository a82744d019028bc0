"""Hard cases stay numerically stable (the instability detector stays silent on them), and
the one case meant to fail is caught: the still tank without the hydrostatic correction.

Every case asserts, over its whole run:
  * no NaN or Inf in any frame;
  * no water particle through a wall: the run completes (the solver stops at the first
    particle past a first dummy layer or across a thin plate) and the last frame's water lies
    inside the domain;
  * |rho/rho0 - 1| < 3 % at every /series sample (DRHO_LIMIT: a threshold that tells a
    stable run from an unstable one, not a bound on the accuracy; below);
  * energy: the water's total mechanical energy E = E_pot + E_kin never rises above
    E(0) + E_in(t) + 0.5 % of its initial potential energy above its lowest particle.  An
    inviscid flow gains energy only through an inflow (outflow buffers and sinks only take
    water, and its energy, away), and an inflow of discharge q, depth H and velocity U = q/H
    brings in at most rho q (g (z_bed + H - datum) + U^2/2) per unit time (the potential and
    kinetic energy carried in, rho q g (H/2 + z_bed - datum) + rho q U^2/2, plus the work of
    the hydrostatic pressure at the section, rho g U H^2/2), plus the energy of one column
    of it, rho dx H (g (z_bed + H/2 - datum) + U^2/2), as the buffer releases its water a
    whole lattice column at a time (all rows cross at once); the 0.5 % is the elastic
    energy the weakly compressible water can give back (ENERGY_LIMIT, derived below), and
    it leaves room for the sampling;
  * exact particle bookkeeping: injected - deleted = present - initial at every sample.

Short versions run in the default suite; `bash scripts/test.sh -m slow` runs the long ones.
"""

import math

import numpy as np
import pytest

import weirsph
from helpers import run_cli
from weirsph.scene.schema import reference_depth
from weirsph.solver import InstabilityError

#: |rho/rho0 - 1| that no water particle of a stable run reaches: a threshold of instability
#: detection, not of accuracy.  A stable run's deviation is set by its sound speed: the
#: hydrostatic compression g H_ref/c0^2 (0.5 % with c0 = "auto", 10 sqrt(2 g H_ref)) plus
#: about Ma^2 from the flow, Ma = |u|max/c0 (1 % at METHOD §1's design Ma = 0.1), and an impact
#: adds its peak to it.  Measured over the short cases (/series maximum; Ma from the frames'
#: largest speed): tank 0.47 % (g H_ref/c0^2 = 0.50 %), high-Froude inflow 0.15 % (Ma = 0.10),
#: weir gate 0.65 % (Ma = 0.086), coarse dam break 1.38 % (Ma = 0.089), dam break 1.90 %,
#: thin plate struck 2.23 % and weir jet on the dry bed 2.33 % (Ma = 0.12), 1.15 to 1.35 times
#: g H_ref/c0^2 + Ma^2 where the water strikes a solid.  An instability grows without bound:
#: 3 % lies above every stable peak and below the detector's own default (5 %,
#: stability.max_density_deviation), so a run that passes it is failing, not inaccurate.
DRHO_LIMIT = 0.03

#: the rise of E_pot + E_kin, as a fraction of the initial potential energy above the lowest
#: particle (ref), that the elastic energy of the weakly compressible water can account for:
#: derived.  Per unit mass the water stores c0^2 delta^2/2 at delta = rho/rho0 - 1, at most
#: delta = g H_ref/c0^2 (still water's compression at the bed), so it holds at most
#: (g H_ref)^2/(2 c0^2) per unit mass against ref's g H_ref/2 (the water's mean height above
#: its lowest particle is about H_ref/2): a fraction g H_ref/c0^2, which is 1/200 at the
#: softest sound speed these cases use, c0 = 10 sqrt(2 g H_ref) ("auto"; a stiffer c0 stores
#: less, checked in assert_stable).  Energy the flow compresses into the water comes from E
#: and goes back to it, so E can rise above E(0) + E_in by at most this store.  The
#: hydrostatic start holds a third of it (g H_ref/(3 c0^2)); the rest is room for the sampling
#: and the scheme's own drift (measured over the short cases: at most 0.087 % of ref, the
#: coarse still tank; 0.057 to 0.073 % elsewhere, or a fall).
ENERGY_LIMIT = 0.005


def inflow_energy_bound(scene: dict, rho0: float, g: float, dx: float) -> tuple[float, float]:
    """(power [W/m], one column's energy [J/m]) an inflow brings in, at most (module docstring)."""
    inflow = scene["inflow"]
    if inflow is None:
        return 0.0, 0.0
    depth = inflow["depth"] if isinstance(inflow["depth"], (int, float)) else scene["depth"]
    if inflow.get("velocity") is not None:
        u = float(inflow["velocity"])
        q = u * depth
    else:
        q = float(inflow["discharge"])
        u = q / depth
    datum = scene["datum_z"]
    power = rho0 * q * (g * (inflow["bed"] + depth - datum) + 0.5 * u * u)
    column = rho0 * dx * depth * (g * (inflow["bed"] + 0.5 * depth - datum) + 0.5 * u * u)
    return power, column


def assert_stable(result):
    assert result.status == "complete", result.summary
    s = result.series
    for k in range(len(result)):
        f = result.frame(k)
        for name in ("x", "z", "u", "w", "rho", "p"):
            assert np.all(np.isfinite(getattr(f, name))), (k, name)
    assert s["max_drho"].max() < DRHO_LIMIT, s["max_drho"].max()
    np.testing.assert_array_equal(s["n_injected"] - s["n_deleted"], s["n_present"] - s["n_present"][0])
    sc = result.scene
    last = result.frame(-1)
    water = last.kind == 0
    (x0, x1), (z0, z1) = sc["domain"]["x"], sc["domain"]["z"]
    assert np.all((last.x[water] > x0) & (last.x[water] < x1) & (last.z[water] > z0) & (last.z[water] < z1))
    f0 = result.frame(0)
    w0 = f0.kind == 0
    g = math.hypot(result.parameters["gx"], result.parameters["gz"])
    rho0 = result.parameters["rho0"]
    dx = result.parameters["dx"]
    ref = g * rho0 * dx * dx * np.sum(f0.z[w0] - f0.z[w0].min())  # lattice mass, within 0.5 %
    # the premise of ENERGY_LIMIT: a sound speed no softer than "auto"'s
    assert g * reference_depth(sc.data) / result.parameters["c0"] ** 2 <= ENERGY_LIMIT * (1 + 1e-9)
    e = s["E_pot"] + s["E_kin"]
    power, column = inflow_energy_bound(sc, rho0, g, dx)
    allowed = e[0] + power * s["time"] + column + ENERGY_LIMIT * ref
    excess = np.max(e - allowed)
    assert excess < 0, excess / ref
    return result


# ------------------------------------------------------------------------------ cases
def dam_break(resolution=20, t_end=1.0, **kw):
    return weirsph.load_scene("dam_break", resolution=resolution, t_end=t_end, **kw)


def dam_break_coarse(resolution=10, t_end=1.0):
    """The dam break at H/dx = 10 (dx = 6 cm), walls thickened to hold 4 dummy layers."""
    return dam_break(resolution=resolution, t_end=t_end, **{
        "domain.x": [-0.3, 1.9], "domain.z": [-0.3, 2.0],
        "wall[0].x": [-0.3, 1.9], "wall[0].z": [-0.3, 0.0],
        "wall[1].x": [-0.3, 0.0], "wall[1].z": [-0.3, 2.0],
        "wall[2].x": [1.6, 1.9], "wall[2].z": [-0.3, 2.0],
    })


def dam_break_on_a_thin_plate(resolution=20, t_end=1.0):
    """The dam-break surge strikes a one-column plate 0.15 m high at x = 1 m and overtops it."""
    base = weirsph.load_scene("dam_break", resolution=resolution, t_end=t_end).data
    plates = [{"name": "obstacle", "x": 1.0, "z": [-0.2, 0.15], "layers": 1}]
    return weirsph.load_scene({**{k: v for k, v in base.items() if k != "plate"}, "plate": plates,
                               "name": "dam_break_thin_plate"})


def high_froude_channel(resolution=10, t_end=0.6):
    """Supercritical inflow: U = 2.5 m/s over H = 0.1 m (Froude number 2.5)."""
    return weirsph.load_scene("open_channel", resolution=resolution, t_end=t_end, depth=0.1, **{
        "inflow.velocity": 2.5, "inflow.depth": 0.1, "fluid[0].velocity": [2.5, 0.0], "fluid[0].z": [0.0, 0.1],
    })


SHORT = {
    "dam_break": dam_break,
    "dam_break_coarse_10": dam_break_coarse,
    "tank_coarse_10": lambda: weirsph.load_scene("hydrostatic_tank", resolution=10, t_end=2.93),
    "weir_gate": lambda: weirsph.load_scene("weir_gate", t_end=0.3),
    "weir_jet_on_dry_bed": lambda: weirsph.load_scene("sharp_crested_weir", resolution=20, t_end=1.0, steady_stop=None),
    "high_froude_inflow": high_froude_channel,
    "thin_plate_struck": dam_break_on_a_thin_plate,
}


#: short cases under -m slow where a long case of the same scene runs there too (the weir
#: with its gate: 0.3 s at its H/dx = 60, 97 s of one core; the long case runs it to its end)
SHORT_IN_SLOW = ("weir_gate",)


@pytest.mark.parametrize("case", [pytest.param(c, marks=pytest.mark.slow) if c in SHORT_IN_SLOW else c
                                  for c in SHORT])
def test_hard_case_stays_stable(case, tmp_path):
    assert_stable(weirsph.run(SHORT[case](), out=tmp_path / case, quiet=True))


def test_weir_jet_reaches_the_bed(tmp_path):
    """The weir case above really is the jet striking the dry bed: by t = 1 s water lies on
    the downstream bed (x > 1.6 m, z < 0.05 m)."""
    r = weirsph.run(weirsph.load_scene("sharp_crested_weir", resolution=20, t_end=1.0, steady_stop=None),
                    out=tmp_path / "w", quiet=True)
    f = r.frame(-1)
    assert np.count_nonzero((f.kind == 0) & (f.x > 1.6) & (f.z < 0.05)) > 20


def test_thin_plate_case_is_overtopped(tmp_path):
    """The thin plate really is struck and overtopped: water is found beyond it."""
    r = weirsph.run(dam_break_on_a_thin_plate(t_end=0.8), out=tmp_path / "p", quiet=True)
    f = r.frame(-1)
    assert np.count_nonzero((f.kind == 0) & (f.x > 1.03)) > 20


# ------------------------------------------------------- the case meant to fail, and its twin
T_SHORT = 6.0  # [s], t* = 26.6 at H = 0.5 m


def test_uncorrected_tank_swells_and_is_stopped(tmp_path):
    """The 1 m still tank at H/dx = 20 without the correction swells (E_pot recorded in
    /series rising steadily) until the energy detector stops it with a clear message: exit
    code 3, the time, the quantity and the particle named, every frame kept, its last good
    state saved; no particle outside the walls."""
    out = tmp_path / "nocorr"
    p = run_cli("run", "hydrostatic_tank", "--out", out, "--set", f"t_end={T_SHORT}",
                "--set", "hydrostatic_correction=false", timeout=600)
    assert p.returncode == 3, p.stderr
    msg = p.stderr.strip().splitlines()[-1]
    assert "unstable at t = " in msg and "total energy" in msg and "particle" in msg
    r = weirsph.Result(out)
    assert r.status == "unstable"
    t_stop = float(msg.split("t = ")[1].split(" s")[0])
    assert 3.0 < t_stop < T_SHORT
    drift = r.energy_drift()
    # the swelling is in the series: E_pot rises steadily, not in a jump
    k = np.searchsorted(r.series["time"], [1.0, 2.0, 3.0, 4.0, 5.0])
    assert np.all(np.diff(drift[k]) > 0)
    assert len(r) >= int(t_stop / r.parameters["output_interval"])
    assert (out / "checkpoint.h5").exists()
    f = r.frame(-1)
    w = f.kind == 0
    assert np.all((f.x[w] > 0) & (f.x[w] < 1.0) & (f.z[w] > 0))


@pytest.mark.slow
def test_corrected_tank_has_no_event(tmp_path):
    """The same tank with the correction over the same time: complete, E_pot within 0.05 %.
    (Slow: 88 s of one core; the default suite checks the corrected tank's drift over a shorter
    time in tests/test_readme.py and tests/test_tank.py.)"""
    r = weirsph.run(weirsph.load_scene("hydrostatic_tank", t_end=T_SHORT), out=tmp_path / "corr", quiet=True)
    assert_stable(r)
    assert abs(r.energy_drift()).max() < 5e-4


def test_detector_limits_are_scene_keys():
    with pytest.raises(weirsph.SceneError, match="stability.max_mach"):
        weirsph.load_scene("hydrostatic_tank", **{"stability.max_mach": -1.0})
    with pytest.raises(weirsph.SceneError, match="stability"):
        weirsph.load_scene("hydrostatic_tank", **{"stability.max_drho": 0.1})


def test_density_detector_names_the_particle(tmp_path):
    """A run whose c0 is far too small for its flow compresses beyond the limit: it stops
    naming density, the time and the particle."""
    scene = dam_break_coarse().with_values(c0="auto", **{"stability.max_density_deviation": 0.01})
    with pytest.raises(InstabilityError, match="density of particle") as err:
        weirsph.run(scene, out=tmp_path / "d", quiet=True)
    assert err.value.quantity == "density" and err.value.time > 0


# ------------------------------------------------------------------------- long versions
@pytest.mark.slow
def test_corrected_tank_to_t100(tmp_path):
    r = weirsph.run(weirsph.load_scene("hydrostatic_tank"), out=tmp_path / "t100", quiet=True)
    assert_stable(r)
    assert r.t_star[-1] > 99.9


@pytest.mark.slow
def test_uncorrected_tank_to_t100_is_stopped(tmp_path):
    with pytest.raises(InstabilityError, match="total energy") as err:
        weirsph.run(weirsph.load_scene("hydrostatic_tank", hydrostatic_correction=False), out=tmp_path / "n", quiet=True)
    assert err.value.quantity == "energy"


@pytest.mark.slow
@pytest.mark.parametrize("case", ["dam_break", "weir_gate", "weir", "thin_plate"])
def test_hard_case_long(case, tmp_path):
    scene = {
        "dam_break": lambda: weirsph.load_scene("dam_break"),
        "weir_gate": lambda: weirsph.load_scene("weir_gate"),
        "weir": lambda: weirsph.load_scene("sharp_crested_weir", resolution=20),
        "thin_plate": lambda: dam_break_on_a_thin_plate(resolution=30, t_end=2.0),
    }[case]()
    assert_stable(weirsph.run(scene, out=tmp_path / case, quiet=True))
