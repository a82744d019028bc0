"""Run files read back (weirsph.analysis.result): the run's counts, times and steady-stop time
as attributes, and its scene validated again, on short runs."""

from __future__ import annotations

import math
import re

import h5py
import numpy as np
import pytest

import weirsph
from weirsph.scene import Scene

#: open_channel with a steady stop that fires at its first chance (a tolerance no flow misses)
STEADY = {"discharge": "q_mid", "level": "h_mid", "window": 0.05, "after": 0.0, "balance_tolerance": 10.0,
          "discharge_tolerance": 10.0, "level_tolerance": 10.0}


@pytest.fixture(scope="module")
def tank(tmp_path_factory):
    scene = weirsph.load_scene("hydrostatic_tank", resolution=10, t_end=0.02, output_interval=0.01)
    return weirsph.run(scene, out=tmp_path_factory.mktemp("tank"), quiet=True, threads=1)


@pytest.fixture(scope="module")
def steady(tmp_path_factory):
    scene = weirsph.load_scene("open_channel", resolution=10, t_end=0.5, steady_stop=STEADY)
    return weirsph.run(scene, out=tmp_path_factory.mktemp("steady"), quiet=True, threads=1)


def test_counts_and_times_are_attributes(tank):
    assert tank.status == "complete"
    with h5py.File(tank.path, "r") as f:
        attrs = dict(f.attrs)
    assert tank.steps == int(tank.series["step"][-1]) == attrs["steps"] > 0
    assert tank.sweeps == 4 * tank.steps  # rk4: four force sweeps a step
    assert tank.particles == tank.parameters["n_fluid"] + tank.parameters["n_wall"]
    assert 0 < tank.cpu_seconds == attrs["cpu_seconds"]
    assert tank.wall_seconds > 0
    # the summary line says the same numbers (it is for people; the attributes are for programs)
    m = re.search(r"(\d+) particles \(\d+ fluid\), (\d+) steps, ([\d.]+) s wall", tank.summary)
    assert (int(m[1]), int(m[2])) == (tank.particles, tank.steps)
    assert float(m[3]) == pytest.approx(tank.wall_seconds, abs=0.006)
    assert math.isnan(tank.steady_time)  # no steady stop in the scene


def test_steady_time_is_when_the_stop_fired(steady):
    assert steady.status == "complete"
    t = steady.series["time"]
    assert math.isfinite(steady.steady_time) and steady.steady_time < 0.5
    assert steady.steady_time == pytest.approx(t[-1], abs=1e-12)  # the run ended there
    with h5py.File(steady.path, "r") as f:
        assert steady.steady_time == f.attrs["steady_time"]


def test_scene_is_the_validated_scene(tank, steady):
    sc = tank.scene
    assert isinstance(sc, Scene)
    want = weirsph.load_scene("hydrostatic_tank", resolution=10, t_end=0.02, output_interval=0.01)
    assert sc.data == want.data
    assert sc["inflow"] is None and sc["steady_stop"] is None and sc["probe"] == []  # defaults, not absent keys
    assert sc.origin == "hydrostatic_tank" and sc.dx == pytest.approx(tank.parameters["dx"])
    assert steady.scene["steady_stop"] == {"inflow": None, "pool": None, "head_tolerance": 0.005, "pool_tolerance": 0.02,
                                           **STEADY}  # the defaults filled in
    assert steady.scene is steady.scene  # validated once


def test_a_run_file_without_the_attributes_reads_as_unknown(tank, tmp_path):
    """Files written before weirsph recorded them (or by a killed run) give None and NaN."""
    import shutil

    path = tmp_path / "run.h5"
    shutil.copy(tank.path, path)
    with h5py.File(path, "a") as f:
        for k in ("steps", "sweeps", "particles", "wall_seconds", "cpu_seconds"):
            del f.attrs[k]
    r = weirsph.Result(path)
    assert r.steps is None and r.sweeps is None and r.particles is None
    assert math.isnan(r.wall_seconds) and math.isnan(r.cpu_seconds) and math.isnan(r.steady_time)
    np.testing.assert_array_equal(r.series["E_pot"], tank.series["E_pot"])


def test_the_two_depths_are_recorded_apart(tmp_path):
    """The run file records the key depth (it set dx) and the reference depth (it scales t*)
    under their own names; a file from before the split, whose "depth" was the reference
    depth, reads the same."""
    import shutil

    scene = weirsph.load_scene("hydrostatic_tank", resolution=10, t_end=0.01, output_interval=0.01, depth=0.25)
    r = weirsph.run(scene, out=tmp_path / "run", quiet=True, threads=1)
    assert r.parameters["depth"] == 0.25 and r.parameters["dx"] == pytest.approx(0.025)
    assert r.reference_depth == r.parameters["reference_depth"] == pytest.approx(0.5)  # the 0.5 m water block
    g = math.hypot(r.parameters["gx"], r.parameters["gz"])
    np.testing.assert_allclose(r.t_star, r.series["time"] * math.sqrt(g / 0.5), rtol=1e-15)
    old = tmp_path / "old.h5"
    shutil.copy(r.path, old)
    with h5py.File(old, "a") as f:
        prm = f["parameters"].attrs
        prm["depth"] = prm["reference_depth"]
        del prm["reference_depth"]
    assert weirsph.Result(old).reference_depth == r.reference_depth
    np.testing.assert_array_equal(weirsph.Result(old).t_star, r.t_star)


@pytest.mark.parametrize("stored, fragments", [
    ('depth = = 0.5', ["the run's stored scene (/scene resolved_toml) is not valid TOML", "line 1"]),
    ('name = "x"\ndepth = -1\n', ["the run's scene does not validate", "key 'depth' = -1"]),
])
def test_a_damaged_stored_scene_is_a_run_file_error(tank, tmp_path, stored, fragments):
    """Not a raw TOMLDecodeError: a RunFileError naming the run file and the problem."""
    import shutil

    from weirsph.io.output import RunFileError

    path = tmp_path / "run.h5"
    shutil.copy(tank.path, path)
    with h5py.File(path, "a") as f:
        f["scene"].attrs["resolved_toml"] = stored
    r = weirsph.Result(path)
    with pytest.raises(RunFileError) as err:
        r.scene
    msg = str(err.value)
    assert msg.startswith(f"{path}: ")
    for frag in fragments:
        assert frag in msg
