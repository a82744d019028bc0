"""Physics of the hydrostatic tank (METHOD §7.1) on short, coarse runs (H/dx = 20)."""

import math

import numpy as np
import pytest

import weirsph
from weirsph.particles import FLUID

G = 9.81
RHO0 = 1000.0
H = 0.5


def _tank(tmp_path, t_star, correction, resolution=20, tag=""):
    t_end = t_star / math.sqrt(G / H)
    scene = weirsph.load_scene(
        "hydrostatic_tank", resolution=resolution, t_end=t_end, output_interval=t_end / 4,
        series_interval=t_end / 200, hydrostatic_correction=correction,
    )
    return weirsph.run(scene, out=tmp_path / f"tank{tag}_{correction}", quiet=True)


@pytest.fixture(scope="module")
def tank_runs(tmp_path_factory):
    """The tank to t* = 13 with and without the correction (METHOD §4's plain check)."""
    tmp = tmp_path_factory.mktemp("tank")
    return {c: _tank(tmp, 13.0, c) for c in (True, False)}


def test_bed_pressure_is_hydrostatic(tank_runs):
    """Bottom fluid row, extrapolated to the bed, carries rho0 g H within 2 %."""
    r = tank_runs[True]
    for k in range(1, len(r)):
        f = r.frame(k)
        fl = f.kind == FLUID
        zb = f.z[fl].min()
        row = fl & (f.z < zb + 0.25 * r.parameters["dx"]) & (f.x > 0.1) & (f.x < 0.9)
        assert row.sum() > 20
        p_bed = np.mean(f.p[row] + RHO0 * G * f.z[row])  # hydrostatic step from the row down to z = 0
        assert abs(p_bed / (RHO0 * G * H) - 1) < 0.02, (f.time, p_bed)


def test_pressure_profile_is_linear(tank_runs):
    """p(z) of the interior fluid follows rho0 g (H - z) within 2 % of rho0 g H."""
    f = tank_runs[True].frame(-1)
    fl = (f.kind == FLUID) & (f.x > 0.1) & (f.x < 0.9) & (f.z < 0.45)
    err = (f.p[fl] - RHO0 * G * (H - f.z[fl])) / (RHO0 * G * H)
    assert np.abs(err).max() < 0.02


def test_no_particle_through_a_wall(tank_runs):
    for r in tank_runs.values():
        assert r.status == "complete"
        for k in range(len(r)):
            f = r.frame(k)
            fl = f.kind == FLUID
            dx = r.parameters["dx"]
            # fluid stays inside the tank [0, 1] x [0, ...] up to half a spacing
            assert f.x[fl].min() > -0.5 * dx and f.x[fl].max() < 1.0 + 0.5 * dx
            assert f.z[fl].min() > -0.5 * dx
            assert fl.sum() == 800


def test_still_water_stays_still(tank_runs):
    f = tank_runs[True].frame(-1)
    fl = f.kind == FLUID
    assert np.hypot(f.u[fl], f.w[fl]).max() < 0.05  # a few cm/s at most (METHOD §4)


def test_correction_reduces_energy_drift(tank_runs):
    """METHOD §4: at t* = 13, +0.006 % with the correction against +0.67 % without."""
    on = tank_runs[True].energy_drift()
    off = tank_runs[False].energy_drift()
    assert abs(on[-1]) < 0.0005            # below 0.05 %
    assert off[-1] > 0.003                  # the uncorrected tank swells (> 0.3 %)
    assert abs(on[-1]) < 0.1 * abs(off[-1])
    # and the uncorrected swelling grows steadily
    half = len(off) // 2
    assert off[-1] > off[half] > 0


def test_density_stays_within_one_percent(tank_runs):
    for r in tank_runs.values():
        assert r.series["max_drho"].max() < 0.01


@pytest.mark.slow
def test_tank_to_t_star_100_with_correction(tmp_path):
    """The paper's figure at H/dx = 20: |drift| at t* = 100 at or below 0.2 %."""
    r = _tank(tmp_path, 100.0, True)
    assert r.status == "complete"
    assert abs(r.energy_drift()[-1]) < 0.002
