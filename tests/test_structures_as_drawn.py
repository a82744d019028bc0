"""Structures stand where the scene draws them (weirsph.scene.geometry.lattice_origin): the
lattice's origin puts the weir's crest (or the first structure's line) on a lattice line at
every resolution; a line the lattice cannot honour is named with its shift and the nearest
resolutions that fit."""

from __future__ import annotations

import math

import numpy as np
import pytest

import weirsph
from weirsph.cli import geometry_warnings
from weirsph.compile import compile_scene, lattice_crest
from weirsph.particles import INFLOW, WALL, WALL_FIRST
from weirsph.scene.geometry import fitting_resolutions, lattice_fit, lattice_origin, structure_lines


def user_weir(resolution: float) -> weirsph.Scene:
    """The engineer's weir: w = 0.25 m, q = 0.10 m^2/s, thin plate at x = 1.2 m, 2.5 m flume."""
    sc = weirsph.load_scene("sharp_crested_weir")
    return sc.with_values(**{"resolution": resolution, "weir.height": 0.25, "weir.x": 1.2,
                             "plate[0].x": 1.2, "plate[0].z": [-0.15, 0.25], "inflow.discharge": 0.10,
                             "depth": 0.39, "domain.x": [-0.25, 2.7], "outflow.x": 2.5,
                             "fluid[0].x": [0.0, 1.2], "wall[0].x": [-0.25, 2.7]})


@pytest.mark.parametrize("resolution", [12, 16, 20, 20.28, 33.3])
def test_the_crest_is_built_where_drawn_at_every_resolution(resolution):
    """At H/dx = 12, 16, 20 the lattice from (0, 0) built this crest at 0.2600, 0.2438 and
    0.2535 m (up to 4 % of w); with the origin on the crest it stands at 0.25 m within 1e-3 w,
    and the upstream face at x = 1.2 m, in the dummies themselves, not only in the report."""
    sc = user_weir(resolution)
    x, z = lattice_crest(sc)
    assert abs(z - 0.25) <= 1e-3 * 0.25
    assert abs(x - 1.2) <= 1e-3 * 0.25
    c = compile_scene(sc)
    s = c.store
    wall = (s.kind[: s.n] == WALL) | (s.kind[: s.n] == WALL_FIRST)
    near = wall & (np.abs(s.x[: s.n] - (1.2 + 0.5 * sc.dx)) < 0.25 * sc.dx)
    assert abs(s.z[: s.n][near].max() + 0.5 * sc.dx - 0.25) < 1e-9
    assert not lattice_fit(sc.data)


def test_the_old_lattice_moved_the_crest():
    """The premise: from (0, 0) the lattice line nearest to 0.25 m at H/dx = 12 is 0.2600 m
    (dx = 0.0325 m, depth 0.39 m), as the engineer found: the origin is what puts the crest back."""
    sc = user_weir(12)
    dx = sc.dx
    assert round(0.25 / dx) * dx == pytest.approx(0.26)
    assert sc.lattice_origin[1] != 0.0


def test_an_origin_of_zero_where_the_structures_fit_already():
    """A scene whose structures lie on lattice lines from (0, 0) keeps (0, 0), bit for bit (the
    regression digests of such scenes do not move), and so does one with polygon walls, whose
    dummies follow the outline."""
    for name in ("sluice_gate", "broad_crested_weir", "weir_gate", "hydrostatic_tank", "ogee_spillway",
                 "bevelled_weir"):
        sc = weirsph.load_scene(name)
        assert sc.lattice_origin == (0.0, 0.0), name
    assert weirsph.load_scene("sharp_crested_weir").lattice_origin != (0.0, 0.0)   # 0.3/dx = 46.15


def test_the_inflow_and_the_outflow_sit_on_the_same_lattice():
    """The buffers' columns and rows are lattice cells of the shifted lattice too: every inflow
    particle's x and z are an origin plus a half-integer number of dx."""
    sc = user_weir(16)
    c = compile_scene(sc)
    sim = weirsph.Simulation(c)
    s = sim.store
    ox, oz = sc.lattice_origin
    inflow = s.kind[: s.n] == INFLOW
    assert inflow.any()
    for v, o in ((s.x[: s.n][inflow], ox), (s.z[: s.n][inflow], oz)):
        k = (v - o) / sc.dx - 0.5
        assert np.allclose(k, np.round(k), atol=1e-9)


def test_a_line_that_cannot_be_honoured_is_named_with_the_resolutions_that_fit():
    """The weir_gate's plates stand 0.02 m apart in z (its opening); at H/dx = 20 (dx = 0.015 m)
    no origin puts both edges of the opening on lattice lines: the warning names the lines,
    the shift, and resolutions at which all fit (multiples of 30: dx = 0.01 m / n)."""
    sc = weirsph.load_scene("weir_gate").with_values(resolution=20)
    misfits = lattice_fit(sc.data)
    assert misfits and all(abs(sh) > 1e-3 * ln.size for ln, sh in misfits)
    below, above = fitting_resolutions(sc.data)
    assert below is None and above == pytest.approx(30.0)
    assert not lattice_fit(sc.with_values(resolution=above).data)
    lines = geometry_warnings(sc)
    assert len(lines) == len(misfits)
    assert "plate[1]" in lines[0] and "mm" in lines[0] and "30" in lines[0]
    assert geometry_warnings(weirsph.load_scene("weir_gate")) == []


def test_structure_lines_name_the_crest_the_lip_and_the_sill():
    """The lines: the weir's crest first; a gate's free lower edge (not a plate's foot in the
    bed, not an edge resting on a plate that stays); a sill's top, not the bed's."""
    weir = [ln.label for ln in structure_lines(weirsph.load_scene("sharp_crested_weir").data)]
    assert weir[0].startswith("the weir's crest (z = 0.3")
    gate = [ln.label for ln in structure_lines(weirsph.load_scene("sluice_gate").data)]
    assert any("lower edge of plate[0] ('gate') (z = 0.05" in t for t in gate)
    crest = [ln.label for ln in structure_lines(weirsph.load_scene("broad_crested_weir").data)]
    assert crest == ["the top of wall[1] ('crest') (z = 0.2 m)"]
    wg = [ln.label for ln in structure_lines(weirsph.load_scene("weir_gate").data)]
    assert not any("lower edge of plate[3]" in t for t in wg)   # rests on the weir above the gate


def test_the_run_file_keeps_its_lattice(tmp_path):
    """A run records its origin; reading it back measures on that lattice, and a file that
    records none (written before) is read on (0, 0)."""
    import h5py

    sc = user_weir(12).with_values(t_end=0.02, output_interval=0.01)
    r = weirsph.run(sc, tmp_path / "run", quiet=True)
    assert tuple(r.parameters["lattice_origin"]) == pytest.approx(sc.lattice_origin)
    assert r.scene.lattice_origin == pytest.approx(sc.lattice_origin)
    with h5py.File(r.path, "a") as f:
        del f["parameters"].attrs["lattice_origin"]
    old = weirsph.Result(r.path)
    assert old.scene.lattice_origin == (0.0, 0.0)
    assert math.isclose(lattice_crest(old.scene)[1], 0.26)
