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
from weirsph import _core, compile, core, particles
from weirsph.analysis import interpolate
from weirsph.scene import INTEGRATORS
from weirsph.particles import FLUID, INFLOW, OUTFLOW, WALL, WALL_FIRST, ParticleStore

COPY_MESSAGES = ("copied an array", "created an array from object")


def routines():
    return sorted(
        name for name in dir(_core)
        if not name.startswith("_") and type(getattr(_core, name)).__name__ == "fortran"
    )


def test_all_routines_found():
    assert set(routines()) >= {
        "kernel_values", "gaussian_exp", "eos_pressure", "eos_density", "omp_threads", "neighbour_pairs", "neighbour_counts",
        "force_sweep", "time_step", "particle_kind_codes", "core_sizes", "core_names", "cell_list",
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


class StoreView:
    """The store's arrays as core.force_sweep reads them, any of them replaceable."""

    def __init__(self, store, **replace):
        for name in ("state", "m", "kind", "face", "surface", "ghost", "aux", "rates", "y0", "acc", "cell_of", "order",
                     "packed", "turbulence"):
            setattr(self, name, getattr(store, name))
        self.n = store.n
        for name, arr in replace.items():
            setattr(self, name, arr)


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
    view = StoreView(store, m=store.m.astype(np.float32))  # m is intent(in): f2py copies it
    capfd.readouterr()
    assert core.force_sweep(view, phys.record(), grid, cell_start) == 0
    assert "copied an array" in capfd.readouterr().err


def test_force_sweep_store_arrays_not_copied(capfd, scene):
    store, phys, grid, cell_start = scene
    capfd.readouterr()
    status = core.force_sweep(store, phys.record(), grid, cell_start, phys.plate_args())
    assert status == 0
    no_copy_messages(capfd)
    # and the results really landed in the store's own arrays
    assert np.any(store.rates[: store.n, 4] != 0.0) and np.any(store.aux[: store.n, 0] != 0.0)


@pytest.mark.parametrize("routine", core.SCHEMES)
def test_step_store_arrays_not_copied(capfd, scene, routine):
    store, phys, grid, cell_start = scene
    x0 = store.state[: store.n, 0].copy()
    capfd.readouterr()
    dt, status, bad = core.step(routine, store, phys.record(), grid, cell_start, 0.4, 1.0, phys.plate_args())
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
    ["state_c_order", "state_float32", "rates_c_order", "aux_c_order", "aux_float32", "kind_int64", "face_int64", "m_float32",
     "cell_start_int64", "packed_c_order", "packed_float32", "turbulence_c_order", "turbulence_float32",
     "ghost_float32"],
)
def test_wrong_arrays_are_copied_or_refused(capfd, scene, bad):
    """A C-ordered or wrong-dtype array either raises (intent(inout): a copy would lose the
    results) or is reported as copied (intent(in)) - never silently accepted."""
    store, phys, grid, cell_start = scene
    name = next(n for n in ("cell_start", "state", "rates", "aux", "kind", "face", "m", "packed", "turbulence", "ghost")
                if bad.startswith(n + "_"))
    how = bad[len(name) + 1 :]
    arr = cell_start if name == "cell_start" else getattr(store, name)
    if how == "c_order":
        # aux goes to Fortran as its transpose: a C-ordered transpose is an F-ordered aux
        arr = np.asfortranarray(arr) if name == "aux" else np.ascontiguousarray(arr)
        assert arr.ndim == 2 and (arr.T if name == "aux" else arr).flags.f_contiguous is False
    else:
        arr = arr.astype({"float32": np.float32, "int64": np.int64}[how])
    view = StoreView(store, **({} if name == "cell_start" else {name: arr}))
    capfd.readouterr()
    try:
        core.force_sweep(view, phys.record(), grid, arr if name == "cell_start" else cell_start)
    except (ValueError, TypeError) as exc:  # f2py refuses an intent(inout) copy
        assert "intent(inout)" in str(exc) or "failed" in str(exc)
        return
    assert any(msg in capfd.readouterr().err for msg in COPY_MESSAGES)


def test_packed_too_small_is_refused(scene):
    """The sweeps' work array must have LANES rows past the last particle (a block reads up
    to LANES - 1 rows past its last candidate) and N_PACKED columns: status -1 otherwise,
    before anything is written."""
    store, phys, grid, cell_start = scene
    rates = store.rates.copy()
    for shape in ((store.n + core.LANES - 1, core.N_PACKED), (store.capacity + core.LANES, core.N_PACKED - 1)):
        view = StoreView(store, packed=np.zeros(shape, order="F"))
        assert core.force_sweep(view, phys.record(), grid, cell_start) == -1
        assert np.array_equal(store.rates, rates)
    view = StoreView(store, packed=np.zeros((store.n + core.LANES, core.N_PACKED), order="F"))
    assert core.force_sweep(view, phys.record(), grid, cell_start) == 0


def test_turbulence_work_too_small_is_refused(scene):
    """With the turbulence closure on, its work array must have LANES rows past the last
    particle (its blocks read them, as packed's) and N_TURB columns: status -1 otherwise,
    nothing written; with it off the array is not touched, whatever its shape."""
    store, _, grid, cell_start = scene
    phys = Physics(turbulence=1, eddy_length=0.1 * Physics().dx)
    rates = store.rates.copy()
    for shape in ((store.n + core.LANES - 1, core.N_TURB), (store.capacity + core.LANES, core.N_TURB - 1)):
        view = StoreView(store, turbulence=np.zeros(shape, order="F"))
        assert core.force_sweep(view, phys.record(), grid, cell_start) == -1
        assert np.array_equal(store.rates, rates)
    assert core.force_sweep(StoreView(store, turbulence=np.zeros((store.n + core.LANES, core.N_TURB), order="F")),
                            phys.record(), grid, cell_start) == 0
    tiny = np.zeros((1, 1), order="F")
    assert core.force_sweep(StoreView(store, turbulence=tiny), Physics().record(), grid, cell_start) == 0
    assert tiny[0, 0] == 0.0


def test_grid_too_fine_for_the_walk_is_refused(scene):
    """A sweep on cells smaller than half the support would miss neighbours (the walk
    reaches two cells each way): status -1, nothing written; half the support is accepted."""
    store, phys, _, _ = scene
    rates = store.rates.copy()
    fine = grid_around(store.x, store.z, 0.499 * KAPPA * phys.dx)
    assert core.force_sweep(store, phys.record(), fine, np.zeros(fine.ncell + 1, dtype=np.int32)) == -1
    assert np.array_equal(store.rates, rates)
    half = grid_around(store.x, store.z, 0.5 * KAPPA * phys.dx)
    assert core.force_sweep(store, phys.record(), half, np.zeros(half.ncell + 1, dtype=np.int32)) == 0


def test_packed_grows_with_the_store():
    store = ParticleStore(16)
    assert store.packed.shape == (16 + core.LANES, core.N_PACKED) and store.packed.flags.f_contiguous
    assert store.turbulence.shape == (16 + core.LANES, core.N_TURB) and store.turbulence.flags.f_contiguous
    store.add(np.zeros(40), np.zeros(40), 0.0, 0.0, 1000.0, 1.0, FLUID)
    assert store.packed.shape == (store.capacity + core.LANES, core.N_PACKED) and store.capacity >= 40
    assert store.turbulence.shape == (store.capacity + core.LANES, core.N_TURB)


def test_particle_kind_codes():
    codes = np.array(core.particle_kind_codes())
    assert codes.tolist() == [FLUID, WALL, WALL_FIRST, INFLOW, OUTFLOW]
    assert codes.tolist() == [ref.FLUID, ref.WALL, ref.WALL_FIRST, ref.INFLOW, ref.OUTFLOW]
    assert len(set(codes.tolist())) == 5


# --------------------------------------------------------------------------- the layout
def test_layout_names():
    """core's view of fortran/parameters.f90: every record entry, flag bit, state column and
    aux field has a name, the names are unique, and the record holds the physics the sweep
    reads (so a gap or a clash of indices shows here)."""
    for names in (core.RECORD, core.FLAGS, core.STATE, core.AUX):
        assert names and all(names) and len(set(names)) == len(names)
        assert all(re.fullmatch(r"[a-z][a-z0-9_]*", n) for n in names)
    assert {"dx", "rho0", "c0", "gx", "gz", "repulsion_d"} <= set(core.RECORD)
    assert {"hydrostatic_correction", "wall_repulsion", "inflow_pressure"} <= set(core.FLAGS)
    assert set(core.OWNER) == set(core.RECORD)
    assert set(core.OWNER.values()) - {None} <= set(core.FLAGS)
    assert core.OWNER["dx"] is None and core.OWNER["repulsion_d"] == "wall_repulsion"


def test_store_layout_agrees():
    """The store's column names (particles.py) are the core's (parameters.f90)."""
    assert core.STATE == particles.STATE_FIELDS
    assert core.AUX == particles.AUX_FIELDS
    for cols in ("state", "rates", "y0", "acc"):
        assert particles.ParticleStore.ARRAYS[cols][0] == len(core.STATE)
    assert particles.ParticleStore.ARRAYS["aux"][0] == len(core.AUX)


def test_constants_agree():
    """kappa and the thin-plate limit are the core's: the package reads them from core.py
    and restates neither (a literal would drift from fortran/kernel.f90 unnoticed); only the
    NumPy reference restates kappa, on purpose, and must agree."""
    import re
    from pathlib import Path

    assert core.KAPPA == 3.0
    assert ref.KAPPA == core.KAPPA
    assert core.no_plates()[1].shape == (4, core.MAX_THIN_PLATES)
    package = Path(core.__file__).parent
    literal = re.compile(r"^\s*(KAPPA|MAX_THIN_PLATES)\s*(:[^=]*)?=\s*[0-9]", re.MULTILINE)
    restated = [str(p.relative_to(package)) for p in package.rglob("*.py") if literal.search(p.read_text(encoding="utf-8"))]
    assert restated == [], restated
    assert compile.KAPPA is core.KAPPA and interpolate.KAPPA is core.KAPPA


def test_integrators_are_the_core_schemes():
    """Every integrator a scene may name is a scheme of the core's time_step, by the name the
    core exports, and every scheme is reachable from a scene; an unknown scheme code is
    refused (status -1), not run as another."""
    assert sorted(i.routine for i in INTEGRATORS.values()) == sorted(core.SCHEMES)
    assert set(INTEGRATORS["rk4"].work) == {"y0", "acc"} and INTEGRATORS["symplectic"].work == ("y0",)


def _wider(arr):
    out = np.zeros((arr.shape[0], arr.shape[1] + 1), order="C" if arr.flags.c_contiguous else "F")
    out[:, : arr.shape[1]] = arr
    return out


@pytest.mark.parametrize("blocks", [("state", "rates"), ("aux",)])
def test_blocks_of_another_width_refused(scene, blocks):
    """The core takes its blocks' widths from the arrays and checks them against its own
    layout (sweep.f90: prepare_call): blocks one column wider are refused (status -1), with
    nothing written; state and rates of different widths f2py refuses itself."""
    store, phys, grid, cell_start = scene
    rates = store.rates.copy()
    view = StoreView(store, **{name: _wider(getattr(store, name)) for name in blocks})
    assert core.force_sweep(view, phys.record(), grid, cell_start, phys.plate_args()) == -1
    assert np.array_equal(store.rates, rates)
    if blocks == ("state", "rates"):
        with pytest.raises(ValueError, match="rates"):
            core.force_sweep(StoreView(store, state=_wider(store.state)), phys.record(), grid, cell_start)


def test_unknown_scheme_refused(scene):
    store, phys, grid, cell_start = scene
    before = store.state.copy()
    rec = phys.record()
    count, geometry = phys.plate_args()
    s = store
    dt, status, bad = _core.time_step(
        len(core.SCHEMES) + 1, s.n, s.state, s.m, s.kind, s.face, s.surface, s.ghost, s.aux.T, s.rates, s.y0, s.acc, rec.record,
        rec.flags,
        count, geometry, *grid.args(), s.cell_of, cell_start, s.order, s.packed, s.turbulence, *core.NO_WALL_INDEX.args(),
            0.4, 1.0)
    assert status == -1 and dt == 0.0
    assert np.array_equal(store.state, before)


def test_physics_by_name():
    """core.physics puts each named value at its index and sets each named flag's bit."""
    values = {name: 1.5 + k for k, name in enumerate(core.RECORD)}
    phys = core.physics({**values, "not_a_parameter": 7.0}, core.FLAGS)
    assert phys.record.dtype == np.float64 and phys.record.shape == (len(core.RECORD),)
    assert all(phys[name] == v for name, v in values.items())
    assert phys.flags == 2 ** len(core.FLAGS) - 1
    assert all(phys.on(f) for f in core.FLAGS)
    one = core.physics(values, ["wall_repulsion"])
    assert one.flags == 1 << core.FLAGS.index("wall_repulsion") and not one.on("inflow_pressure")
    with pytest.raises(ValueError, match="not a flag"):
        core.physics(values, ["no_such_term"])
    with pytest.raises(KeyError, match="dx"):
        core.physics({k: v for k, v in values.items() if k != "dx"})
    # an entry of a term that is off may be left out (it is then 0); of a term that is on, not
    partial = {k: v for k, v in values.items() if k != "repulsion_d"}
    assert core.physics(partial)["repulsion_d"] == 0.0
    with pytest.raises(KeyError, match="repulsion_d"):
        core.physics(partial, ["wall_repulsion"])


def test_record_entries_reach_the_sweep(scene):
    """A record entry reaches the sweep at the index the sweep reads: raising gx (gz) by
    1 m/s^2 raises du/dt (dw/dt) of every fluid particle out of the walls' and buffers'
    reach by 1 and changes nothing else there (no correction: phi does not enter drho/dt)."""
    store, phys, grid, cell_start = scene
    n = store.n
    fluid = store.kind[:n] == FLUID
    others = ~fluid
    d2 = (store.x[:, None] - store.x[others][None, :]) ** 2 + (store.z[:, None] - store.z[others][None, :]) ** 2
    inner = fluid & (d2.min(axis=1) > (KAPPA * phys.dx * 1.5) ** 2)
    assert inner.sum() >= 10
    values = vars(phys)
    assert core.force_sweep(store, core.physics(values), grid, cell_start) == 0
    before = store.rates[:n].copy()
    for name, col in (("gx", 2), ("gz", 3)):
        shifted = core.physics({**values, name: values[name] + 1.0})
        assert core.force_sweep(store, shifted, grid, cell_start) == 0
        diff = store.rates[:n] - before
        np.testing.assert_allclose(diff[inner, col], 1.0, rtol=0, atol=1e-9)
        rest = [c for c in range(5) if c != col]
        assert np.all(diff[inner][:, rest] == 0.0)


def test_bad_record_refused(scene):
    """A record of the wrong length or a plate geometry of the wrong width is refused
    (status -1), not read past its end."""
    store, phys, grid, cell_start = scene
    good = phys.record()
    short = core.Physics(good.record[:-1].copy(), good.flags)
    assert core.force_sweep(store, short, grid, cell_start) == -1
    assert core.force_sweep(store, good, grid, cell_start, (0, np.zeros((4, core.MAX_THIN_PLATES - 1), order="F"))) == -1
    assert core.force_sweep(store, good, grid, cell_start, (core.MAX_THIN_PLATES + 1, core.no_plates()[1])) == -1
    assert core.force_sweep(store, good, grid, cell_start) == 0
