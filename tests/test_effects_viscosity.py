"""The laminar viscosity (Morris et al. 1997; weirsph.effects.viscosity) against the
analytical start-up of plane flow between two walls at rest.

Between walls at z = 0 and z = H the unsteady Stokes equation du/dt = nu d2u/dz2 with
u(0) = u(H) = 0 has the exact solutions u = U sin(n pi z/H) exp(-nu (n pi/H)^2 t) (w = 0,
the nonlinear term vanishes for u = u(z)).  The mode n = 2 carries no net flux, so in a
closed box four depths long the water in the middle third flows as between two infinite
plates while the ends turn it round.  The pair sum (the decay rate), the no-slip dummies
(the profile's shape next to the walls) and the viscous time-step limit are all in play.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import weirsph
from weirsph.particles import FLUID

H, L, U = 1.0, 4.0, 0.01  # depth, length [m]; amplitude [m/s]
NU = 0.01                 # [m^2/s]: Re = U H/nu = 1
TAU = H * H / (4 * math.pi**2 * NU)  # e-folding time of the mode n = 2 [s]


def shear_box(resolution: int, nu: float = NU) -> dict:
    """A closed box (no gravity, zero pressure) filled with water."""
    return {
        "name": "shear_box", "depth": H, "resolution": resolution, "t_end": TAU, "output_interval": TAU,
        "c0": 0.2, "gravity": [0.0, 0.0], "rho0": 1000.0, "nu": nu,
        "domain": {"x": [-0.3, L + 0.3], "z": [-0.3, H + 0.3]},
        "effects": {"hydrostatic_correction": False, "wall_repulsion": False},
        "fluid": [{"x": [0.0, L], "z": [0.0, H], "pressure": "zero"}],
        "wall": [{"x": [-0.3, L + 0.3], "z": [-0.3, 0.0]}, {"x": [-0.3, L + 0.3], "z": [H, H + 0.3]},
                 {"x": [-0.3, 0.0], "z": [0.0, H]}, {"x": [L, L + 0.3], "z": [0.0, H]}],
    }


def decayed_mode_error(resolution: int, t_end: float = TAU) -> tuple[float, float]:
    """Largest deviation of u from the exact mode over the middle of the box at t_end,
    relative to the exact amplitude then, and the fitted amplitude over the exact one."""
    sim = weirsph.Simulation(weirsph.compile_scene(weirsph.load_scene(shear_box(resolution))))
    s = sim.store
    fl = s.mask(FLUID)
    s.state[: s.n, 2][fl] = U * np.sin(2 * math.pi * s.z[fl] / H)
    while sim.t < t_end - 1e-12:
        sim.step(t_end - sim.t)
    mid = s.mask(FLUID) & (np.abs(s.x - 0.5 * L) < 0.5 * H)
    mode = np.sin(2 * math.pi * s.z[mid] / H)
    amplitude = U * math.exp(-sim.t / TAU)
    error = np.abs(s.u[mid] - amplitude * mode).max() / amplitude
    fitted = np.dot(s.u[mid], mode) / np.dot(mode, mode)
    return float(error), float(fitted / amplitude)


def test_shear_mode_decays_as_the_exact_solution():
    """At t = tau (the amplitude down to 1/e) the profile is within 2 % of the exact one at
    H/dx = 30, and closer than at H/dx = 20 (the error falls with resolution)."""
    err30, amp30 = decayed_mode_error(30)
    err20, amp20 = decayed_mode_error(20)
    assert err30 < 0.02, (err30, amp30)
    assert err30 < err20
    assert abs(amp30 - 1) < abs(amp20 - 1)


def test_viscosity_is_off_by_default():
    """nu = 0 (the default) compiles no viscous term: the flag is off and no record entry is
    needed (the sweep then runs no viscous walk: fortran/sweep.f90); nu > 0 switches it on
    with its value in the record."""
    off = weirsph.Simulation(weirsph.compile_scene(weirsph.load_scene("hydrostatic_tank", resolution=10)))
    assert "laminar_viscosity" not in off.c.effects and not off.physics.on("laminar_viscosity")
    on = weirsph.Simulation(weirsph.compile_scene(weirsph.load_scene(shear_box(10))))
    assert on.physics.on("laminar_viscosity")
    from weirsph import core
    assert on.physics.record[core.RECORD.index("nu")] == NU


def test_viscous_time_step_limit():
    """dt <= 0.125 d^2/nu (Morris et al. 1997): a viscous enough scene steps at that limit."""
    scene = weirsph.load_scene(shear_box(10, nu=1.0))
    sim = weirsph.Simulation(weirsph.compile_scene(scene))
    dt = sim.step(1.0)
    assert dt == pytest.approx(0.125 * scene.dx**2 / 1.0, rel=1e-12)


@pytest.mark.parametrize("nu", [-1.0, float("nan"), "thick"])
def test_bad_viscosity_is_refused(nu):
    with pytest.raises(weirsph.SceneError, match="nu"):
        weirsph.load_scene(shear_box(10, nu=nu))
