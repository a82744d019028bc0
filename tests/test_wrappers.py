"""The f2py boundary of ``weirsph._core``: float64/int32 only, no silent copies of the
ParticleStore's arrays, and kind codes that agree between Fortran and Python.

The extension is built with -DF2PY_REPORT_ON_ARRAY_COPY=1 (meson.build): every array f2py
has to copy (wrong dtype, wrong memory order) prints "copied an array: ..." on stderr, and
an argument that is not an array at all prints "created an array from object".
"""

import re

import numpy as np
import pytest

import reference as ref
import weirsph
from helpers import KAPPA, Physics, grid_around, random_scene
from weirsph import _core
from weirsph.particles import FLUID, INFLOW, OUTFLOW, WALL, WALL_FIRST

COPY_MESSAGES = ("copied an array", "created an array from object")


def routines():
    return sorted(
        name for name in dir(_core)
        if not name.startswith("_") and type(getattr(_core, name)).__name__ == "fortran"
    )


def test_all_routines_found():
    assert set(routines()) >= {
        "kernel_values", "gaussian_exp", "eos_pressure", "eos_density", "omp_threads", "neighbour_pairs", "neighbour_counts",
        "force_sweep", "rk4_step", "particle_kind_codes",
    }


@pytest.mark.parametrize("name", routines())
def test_only_float64_and_int32_arrays(name):
    """f2py's signature lists every array as array('d') (float64) or array('i') (int32)."""
    doc = getattr(_core, name).__doc__
    types = re.findall(r"array\('(\w+)'\)", doc)
    assert set(types) <= {"d", "i"}, f"{name}: array types {sorted(set(types))}"
    assert "array('f')" not in doc
    if name != "omp_threads":
        assert types, f"{name}: no arrays in its signature?"


def no_copy_messages(capfd):
    err = capfd.readouterr().err
    assert not any(msg in err for msg in COPY_MESSAGES), err


def _args(store, phys, grid, cell_start):
    return (
        store.n, store.state, store.m, store.kind, store.face, store.aux.T, store.rates,
        *phys.args(), *grid.args(), store.cell_of, cell_start, store.order,
    )


@pytest.fixture
def scene():
    phys = Physics()
    store = random_scene(np.random.default_rng(0), phys)
    grid = grid_around(store.x, store.z, KAPPA * phys.dx, pad=3 * phys.dx)
    cell_start = np.zeros(grid.ncell + 1, dtype=np.int32)
    return store, phys, grid, cell_start


def test_copy_reporting_is_compiled_in(capfd, scene):
    """The negative control: a float32 mass array must be reported as copied (else the
    no-copy tests below could never fail)."""
    store, phys, grid, cell_start = scene
    args = list(_args(store, phys, grid, cell_start))
    args[2] = store.m.astype(np.float32)  # m is intent(in): f2py copies it
    capfd.readouterr()
    assert _core.force_sweep(*args) == 0
    assert "copied an array" in capfd.readouterr().err


def test_force_sweep_store_arrays_not_copied(capfd, scene):
    store, phys, grid, cell_start = scene
    capfd.readouterr()
    status = _core.force_sweep(*_args(store, phys, grid, cell_start))
    assert status == 0
    no_copy_messages(capfd)
    # and the results really landed in the store's own arrays
    assert np.any(store.rates[: store.n, 4] != 0.0) and np.any(store.aux[: store.n, 0] != 0.0)


def test_rk4_step_store_arrays_not_copied(capfd, scene):
    store, phys, grid, cell_start = scene
    x0 = store.state[: store.n, 0].copy()
    capfd.readouterr()
    s = store
    dt, status, bad = _core.rk4_step(
        s.n, s.state, s.m, s.kind, s.face, s.aux.T, s.rates, s.y0, s.acc, *phys.args(), *grid.args(),
        s.cell_of, cell_start, s.order, 0.5, 1.0,
    )
    assert status == 0 and bad == 0 and dt > 0
    no_copy_messages(capfd)
    assert np.any(store.state[: store.n, 0] != x0)  # the step moved the store's particles


def test_simulation_path_not_copied(capfd):
    """The solver's own calls (Simulation.sweep / .step on a compiled built-in scene)."""
    sim = weirsph.Simulation(weirsph.compile_scene(weirsph.load_scene("hydrostatic_tank", resolution=10)))
    capfd.readouterr()
    sim.sweep()
    sim.step(1.0)
    no_copy_messages(capfd)


@pytest.mark.parametrize(
    "bad",
    ["state_c_order", "state_float32", "rates_c_order", "aux_c_order", "aux_float32", "kind_int64", "face_int64", "m_float32", "cell_start_int64"],
)
def test_wrong_arrays_are_copied_or_refused(capfd, scene, bad):
    """A C-ordered or wrong-dtype array either raises (intent(inout): a copy would lose the
    results) or is reported as copied (intent(in)) - never silently accepted."""
    store, phys, grid, cell_start = scene
    args = list(_args(store, phys, grid, cell_start))
    position = {"state": 1, "m": 2, "kind": 3, "face": 4, "aux": 5, "rates": 6, "cell_start": 24}
    name, how = bad.split("_", 1) if not bad.startswith("cell_start") else ("cell_start", bad[len("cell_start_"):])
    arr = args[position[name]]
    if how == "c_order":
        arr = np.ascontiguousarray(arr)
        assert arr.ndim == 2 and not arr.flags.f_contiguous
    else:
        arr = arr.astype({"float32": np.float32, "int64": np.int64}[how])
    args[position[name]] = arr
    capfd.readouterr()
    try:
        _core.force_sweep(*args)
    except (ValueError, TypeError) as exc:  # f2py refuses an intent(inout) copy
        assert "intent(inout)" in str(exc) or "failed" in str(exc)
        return
    assert any(msg in capfd.readouterr().err for msg in COPY_MESSAGES)


def test_particle_kind_codes():
    codes = np.zeros(5, dtype=np.int32)
    _core.particle_kind_codes(codes)
    assert codes.tolist() == [FLUID, WALL, WALL_FIRST, INFLOW, OUTFLOW]
    assert codes.tolist() == [ref.FLUID, ref.WALL, ref.WALL_FIRST, ref.INFLOW, ref.OUTFLOW]
    assert len(set(codes.tolist())) == 5
