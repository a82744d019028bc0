"""What a run's validated scene says about its hydraulics (weirsph.analysis.geometry), on the
built-in scenes: the gate wall and its openings, the imposed inflow discharge, the plates at
a section (their thickness from the scene's defaults), the fluid extent, h0 and the gauge."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import weirsph
from weirsph.analysis import geometry
from weirsph.hydraulics import rehbock_head
from weirsph.io.output import RunFileError


class _Run:
    """What the geometry reads of a run: its validated scene, parameters and series."""

    def __init__(self, name, series=None, **values):
        self.scene = weirsph.load_scene(name, **values)
        self.scene_name = name
        self.parameters = {"gx": 0.0, "gz": -9.81, "dx": self.scene.dx}
        self.series = series or {}
        self.path = Path(f"/runs/{name}/run.h5")


def test_gate_geometry_of_the_weir_gate():
    """The Rehbock and orifice references of weir_gate use crest 0.2 m and the opening 0.03-0.05 m."""
    geo = geometry.gate_geometry(_Run("weir_gate"))
    assert geo["crest_z"] == pytest.approx(0.2) and geo["height"] == pytest.approx(0.2)
    assert geo["openings"] == [pytest.approx((0.03, 0.05))]
    assert geo["x"] == pytest.approx(0.2) and geo["bed"] == 0.0
    assert geometry.gate_geometry(_Run("sharp_crested_weir")) is None  # one plate, no opening
    assert geometry.gate_geometry(_Run("draining_tank")) is None       # no plate


def test_inflow_discharge():
    t = np.array([0.0, 0.2])
    np.testing.assert_allclose(geometry.inflow_discharge(_Run("sharp_crested_weir"), t), 0.203)
    np.testing.assert_allclose(geometry.inflow_discharge(_Run("open_channel"), t), 0.5 * 0.2)  # U H
    assert geometry.inflow_discharge(_Run("weir_gate"), t) is None


def test_plates_at_takes_the_thickness_the_scene_resolved():
    run = _Run("sharp_crested_weir", resolution=20)
    dx = run.scene.dx
    assert geometry.plates_at(run, 1.5 + 0.5 * dx) == [(-0.15, 0.3)]  # layers = 1: one column thick
    assert geometry.plates_at(run, 1.5 + 1.5 * dx) == []
    # without layers the plate takes wall_layers (4 by default): the validated scene says so
    run = _Run("sharp_crested_weir", resolution=20, **{"plate[0].layers": None})
    assert run.scene["plate"][0]["layers"] == 4
    assert geometry.plates_at(run, 1.5 + 3.5 * dx) == [(-0.15, 0.3)]
    assert geometry.plates_at(run, 1.5 + 4.5 * dx) == []


def test_fluid_extent_weir_h0_and_level_gauge():
    tank = _Run("draining_tank")
    assert geometry.fluid_extent(tank) == pytest.approx((0.0, 1.0, 0.0, 0.5))
    assert geometry.weir(tank) == {"x": pytest.approx(1.0), "bed": 0.0, "height": pytest.approx(0.4),
                                   "crest_z": pytest.approx(0.4)}
    assert geometry.weir(_Run("weir_gate")) is None
    with pytest.raises(RunFileError, match="needs a \\[weir\\]"):
        geometry.need_weir(_Run("weir_gate"), "nappe_profiles")
    weir = _Run("sharp_crested_weir")
    assert geometry.nappe_h0(weir) == pytest.approx(float(rehbock_head(0.203, 0.3, 9.81)))  # from the inflow q
    assert geometry.nappe_h0(weir, {"h0": 0.12}) == 0.12  # a probe's own h0 wins
    assert geometry.level_gauge(_Run("weir_gate", series={"level": np.zeros(3)})) == "level"
    assert geometry.level_gauge(_Run("sharp_crested_weir", series={"h_up": np.zeros(3), "h_far": np.zeros(3)})) \
        == weir.scene["steady_stop"]["level"]
    assert geometry.level_gauge(_Run("sharp_crested_weir")) is None
