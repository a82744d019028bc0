"""The accuracy-cost study (weirsph.studies.accuracy_cost, ``weirsph study accuracy-cost``): a tiny tank study
and its CSV/MD/PNG, the Pareto front on hand-made points, restarts, the draining-tank
measurement on a synthetic head, the weir and drain cases end to end, bad arguments."""

from __future__ import annotations

import csv
import io
import json
import math
import re
import shutil
import struct

import matplotlib
import numpy as np
import pytest

import weirsph
from helpers import PNG_MAGIC, run_cli
from weirsph.studies import accuracy_cost as S
from weirsph.hydraulics import draining_tank_head, draining_tank_time, sloshing_period

#: the tiny study: the tank at H/dx = 10 and 12 to t* = 0.5, correction on and off, both
#: integrators: 8 runs of a second
TINY = dict(cases=["tank"], resolutions={"tank": [10, 12]}, t_star=0.5)
SETTINGS = [(r, c, i) for r in (10.0, 12.0) for c in (True, False) for i in ("rk4", "symplectic")]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    # the figure saved at its own size, whatever a matplotlibrc says (savefig.bbox: tight changes it)
    with matplotlib.rc_context({"savefig.bbox": "standard"}):
        return S.run_study(out, serial=True, progress=False, stream=io.StringIO(), **TINY)


def _csv(path):
    with open(path, encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


# ---------------------------------------------------------------------------- the tiny study
def test_tiny_study_writes_one_row_per_run_with_its_settings_and_error(tiny):
    assert sorted(p.name for p in tiny.files) == ["study.csv", "study.md", "study.png"]
    every = _csv(tiny.out / "study.csv")
    assert len(every) == 16  # two metrics for the tank: the E_pot drift and the largest speed
    rows = [r for r in every if r["metric"] == "epot_drift"]
    speeds = [r for r in every if r["metric"] == "largest_speed"]
    assert [r["run"] for r in speeds] == [r["run"] for r in rows]
    got = [(float(r["resolution"]), r["correction"] == "true", r["integrator"]) for r in rows]
    assert got == SETTINGS
    for r, (res, corr, integ) in zip(rows, SETTINGS):
        assert r["case"] == "tank" and r["status"] == "complete" and r["message"] == ""
        assert r["metric"] == "epot_drift" and r["unit"] == "fraction"
        assert float(r["t_star"]) == 0.5 and abs(float(r["t_star_reached"]) - 0.5) < 1e-9
        # the run directory holds the run the row describes: the settings went where they should
        run = weirsph.Result(tiny.out / r["run"])
        # the cost is the run's own record of its time loop's wall time (run.h5), on its one thread
        assert r["threads"] == "1" and float(r["wall_s"]) == run.wall_seconds > 0
        assert float(r["cpu_s"]) == run.wall_seconds * int(r["threads"])
        assert 0 < float(r["process_cpu_s"]) <= 1.1 * float(r["wall_s"]) + 0.05  # one thread: CPU <= wall
        prm = run.parameters
        assert prm["resolution"] == res and bool(prm["hydrostatic_correction"]) == corr
        assert prm["integrator"] == integ
        assert int(r["steps"]) == int(run.series["step"][-1])
        assert int(r["sweeps"]) == int(r["steps"]) * {"rk4": 4, "symplectic": 2}[integ]
        # the error is the drift at the end (t*), recomputed from the run file; sign kept
        drift = float(run.energy_drift()[-1])
        assert float(r["value"]) == drift and float(r["error"]) == abs(drift)
        assert int(r["fluid_particles"]) == {10.0: 200, 12.0: 288}[res]
    # the largest speed: the water's in the last frame (at t*), over sqrt(g H), recomputed here
    for r in speeds:
        run = weirsph.Result(tiny.out / r["run"])
        frame = run.frame(-1)
        water = frame.kind == 0
        want = np.sqrt(frame.u[water] ** 2 + frame.w[water] ** 2).max() / math.sqrt(9.81 * 0.5)
        assert float(r["value"]) == pytest.approx(want, rel=1e-12) and r["unit"] == "sqrt(gH)"
        assert float(r["largest_speed_time"]) == pytest.approx(run.frame_times[-1]) == pytest.approx(float(r["time_s"]))
        assert 0 < float(r["value"]) < 0.2  # water at rest, stirred only by its start
    # without the correction the tank swells: a larger, positive drift at each resolution
    by = {k: float(r["value"]) for k, r in zip(SETTINGS, rows)}
    for res in (10.0, 12.0):
        for integ in ("rk4", "symplectic"):
            assert by[(res, False, integ)] > 0 and abs(by[(res, False, integ)]) > 3 * abs(by[(res, True, integ)])
    # the Pareto flags are those of the rows' own cost and error, metric by metric
    for metric_rows in (rows, speeds):
        front = S.pareto_front([float(r["cpu_s"]) for r in metric_rows], [float(r["error"]) for r in metric_rows])
        assert [r["pareto"] == "true" for r in metric_rows] == list(front) and front.any()


def test_tiny_study_markdown_marks_the_front_and_states_t_star(tiny):
    md = (tiny.out / "study.md").read_text(encoding="utf-8")
    assert md == tiny.markdown
    assert "t* = 0.5" in md and "Pareto front" in md
    table = [line for line in md.splitlines() if line.startswith("| ") and not line.startswith("| H/dx")]
    assert len(table) == 8
    heads = [c.strip() for c in next(line for line in md.splitlines() if line.startswith("| H/dx")).strip("|").split("|")]
    drift, cpu = heads.index("E_pot drift [%]"), heads.index("CPU [s]")
    assert "process CPU [s]" in heads
    assert "largest speed [sqrt(gH)]" in heads and "effects" not in heads  # no effects axis asked for
    rows = {(r["resolution"], r["correction"], r["integrator"]): r for r in tiny.rows if r["metric"] == "epot_drift"}
    cpus = []
    for line in table:
        cells = [c.strip() for c in line.strip("|").split("|")]
        key = (float(cells[0]), cells[1] == "on", cells[2])
        r = rows[key]
        assert ("**" in cells[drift]) == r["pareto"], line
        assert float(cells[drift].strip("*")) == pytest.approx(100 * r["value"], rel=6e-3)  # shown in %
        cpus.append(float(cells[cpu]))
    assert cpus == sorted(cpus)  # by CPU time
    # the front's reading lists exactly the front, cheapest first
    reading = next(line for line in md.splitlines() if line.startswith("Pareto front of"))
    assert reading.count("H/dx") == sum(r["pareto"] for r in tiny.rows if r["metric"] == "epot_drift")


def test_tiny_study_figure(tiny):
    """study.png is a PNG of the figure's size (two panels, the drift and the speed: 9.2 x 4.0 in at 90 dpi) that
    decodes to that many pixels, with the filled markers of the runs with the correction on
    (rk4 tab:blue, symplectic tab:orange) drawn in their colours."""
    png = tiny.out / "study.png"
    data = png.read_bytes()
    assert data[:8] == PNG_MAGIC and data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    assert abs(width - 9.2 * 90) <= 1 and abs(height - 4.0 * 90) <= 1, (width, height)
    from matplotlib import colors, image

    pixels = image.imread(png)
    assert pixels.shape[:2] == (height, width)
    rgb = pixels[..., :3]
    for name in ("tab:blue", "tab:orange"):
        near = np.all(np.abs(rgb - np.array(colors.to_rgb(name), dtype=rgb.dtype)) < 0.02, axis=-1)
        assert near.sum() >= 10, name  # a marker's inside, not a stray antialiased pixel


# ---------------------------------------------------------------------------- Pareto front
def test_pareto_front_excludes_dominated_points():
    #            cheap, bad   mid          dominated by #1   dear, good   same error as #3, dearer
    costs = [1.0, 2.0, 3.0, 4.0, 5.0]
    errors = [4.0, 3.0, 3.5, 1.0, 1.0]
    assert S.pareto_front(costs, errors).tolist() == [True, True, False, True, False]


def test_pareto_front_ties_and_missing_values():
    # identical points: neither beats the other, both on the front
    assert S.pareto_front([1.0, 1.0, 2.0], [2.0, 2.0, 1.0]).tolist() == [True, True, True]
    # same cost, larger error: dominated; same error, larger cost: dominated
    assert S.pareto_front([1.0, 1.0], [2.0, 3.0]).tolist() == [True, False]
    assert S.pareto_front([1.0, 2.0], [2.0, 2.0]).tolist() == [True, False]
    # a failed run (NaN error) is never on the front and excludes nothing
    assert S.pareto_front([1.0, 2.0, 0.5], [math.nan, 1.0, math.inf]).tolist() == [False, True, False]
    assert S.pareto_front([], []).tolist() == []
    with pytest.raises(ValueError, match="shape"):
        S.pareto_front([1.0, 2.0], [1.0])


def test_pareto_front_against_brute_force():
    rng = np.random.default_rng(7)
    for _ in range(50):
        c = rng.integers(0, 6, 12).astype(float)  # small integers: many ties
        e = rng.integers(0, 6, 12).astype(float)
        pts = list(zip(c, e))
        want = [not any(q[0] <= p[0] and q[1] <= p[1] and q != p for q in pts) for p in pts]
        assert S.pareto_front(c, e).tolist() == want


def _run_row(case, res, corr, integ, wall, **metrics):
    if case == "tank":
        metrics.setdefault("largest_speed", 0.01)
    return {"run": f"{case}/{S.run_dir_name(res, corr, integ)}", "case": case, "resolution": res,
            "correction": corr, "integrator": integ, "status": "complete", "wall_s": wall, "particles": 100,
            "steps": 10, "sweeps": 40, "time_s": 1.0, "error": "", **metrics}


def test_study_rows_fronts_are_per_case_and_metric_and_skip_failed_runs():
    runs = [
        _run_row("tank", 20, True, "rk4", 10.0, epot_drift=-1e-4),
        _run_row("tank", 20, False, "rk4", 12.0, epot_drift=2e-3),   # dearer and worse: dominated
        _run_row("tank", 30, True, "rk4", 30.0, epot_drift=5e-5),
        {**_run_row("tank", 40, True, "rk4", 5.0), "status": "unstable", "error": "unstable at t = 1 s: |drho|"},
        _run_row("drain", 20, True, "rk4", 100.0, t_head_error=0.05, head_rms_m=0.004),
        _run_row("drain", 20, False, "rk4", 90.0, t_head_error=math.nan, head_rms_m=0.02),  # head never fell
    ]
    rows = S.study_rows(runs, t_star=13.0)
    flags = {(r["run"], r["metric"]): r["pareto"] for r in rows if r["metric"] != "largest_speed"}
    assert flags == {
        ("tank/res20_correction-on_rk4", "epot_drift"): True,
        ("tank/res20_correction-off_rk4", "epot_drift"): False,
        ("tank/res30_correction-on_rk4", "epot_drift"): True,
        ("tank/res40_correction-on_rk4", "epot_drift"): False,  # failed: no error, never on the front
        # the cheap tank runs do not dominate the drain runs; each metric has its own front
        ("drain/res20_correction-on_rk4", "t_head_error"): True,
        ("drain/res20_correction-off_rk4", "t_head_error"): False,
        ("drain/res20_correction-on_rk4", "head_rms_m"): True,
        ("drain/res20_correction-off_rk4", "head_rms_m"): True,  # cheaper, though worse
    }
    tank = [r for r in rows if r["case"] == "tank" and r["metric"] == "epot_drift"]
    assert [r["value"] for r in tank][:3] == [-1e-4, 2e-3, 5e-5] and tank[0]["error"] == 1e-4
    assert all(r["t_star"] == 13.0 for r in tank)
    assert all(math.isnan(r["t_star"]) for r in rows if r["case"] == "drain")
    failed = tank[3]
    assert math.isnan(failed["value"]) and failed["message"].startswith("unstable at t = 1 s")
    md = S.study_markdown(rows, t_star=13.0)
    assert "unstable: unstable at t = 1 s" in md and "/drho/" in md  # a | in a message does not break the table
    assert md.count("## ") == 2  # tank and drain, no weir section
    drain_lines = [line for line in md.splitlines() if line.startswith("| 20 | off")]
    assert any("n/a" in line for line in drain_lines)


# ---------------------------------------------------------------------------- restarts
def test_restarted_study_skips_finished_runs(tiny, tmp_path):
    out = tmp_path / "again"
    shutil.copytree(tiny.out, out)
    gone = tiny.runs[5]["run"]
    shutil.rmtree(out / gone)
    stamps = {r["run"]: (out / r["run"] / "run.h5").stat().st_mtime_ns for r in tiny.runs if r["run"] != gone}
    log = io.StringIO()
    pytest.importorskip("distributed")
    res = S.run_study(out, workers=1, progress=False, stream=log, **TINY)  # the missing run on Dask
    assert {r["run"]: r["resumed"] for r in res.runs} == {r["run"]: r["run"] != gone for r in tiny.runs}
    assert log.getvalue().count("finished before, not run again") == 7
    for name, stamp in stamps.items():
        assert (out / name / "run.h5").stat().st_mtime_ns == stamp  # not touched
    # the same numbers, the rerun run's to the last bit (the runs are deterministic)
    for a, b in zip(res.rows, tiny.rows):
        assert (a["run"], a["metric"], a["value"], a["steps"], a["sweeps"]) == \
               (b["run"], b["metric"], b["value"], b["steps"], b["sweeps"])
    # another t* is another scene: every tank run runs again
    res = S.run_study(out, serial=True, progress=False, stream=io.StringIO(), cases=["tank"],
                      resolutions={"tank": [10]}, integrators=["symplectic"], corrections=[True], t_star=0.4)
    assert [r["resumed"] for r in res.runs] == [False]
    assert res.rows[0]["t_star"] == 0.4 and abs(res.rows[0]["t_star_reached"] - 0.4) < 1e-9


# ---------------------------------------------------------------------------- the effects axis
def test_effects_variants_name_their_scene_keys():
    assert S.effect_keys("default") == {}
    assert S.effect_keys("shifting") == {"effects.particle_shifting": True}
    assert S.effect_keys(" tensile + shifting ") == {"effects.tensile_instability_control": True,
                                                     "effects.particle_shifting": True}
    assert S.effect_keys("sps+no_repulsion") == {"effects.turbulence": "sps", "effects.wall_repulsion": False}
    # one name for one variant, whatever order it was written in
    assert S.effects_name("tensile+shifting") == S.effects_name("shifting + tensile") == "shifting+tensile"
    assert S.effects_name(" default ") == "default"
    assert S.run_dir_name(20, True, "rk4") == S.run_dir_name(20, True, "rk4", "default") == "res20_correction-on_rk4"
    assert S.run_dir_name(20.5, False, "symplectic", "tensile+shifting") == \
        "res20p5_correction-off_symplectic_effects-shifting+tensile"
    # every name sets keys the scene schema has, and a value it takes
    from weirsph.scene import validate
    from weirsph.runs import scene_table
    base, source, origin = scene_table("hydrostatic_tank")
    for name in S.EFFECT_CHOICES:
        data = {**base, "effects": dict(base.get("effects", {}))}
        for k, v in S.effect_keys(name).items():
            data["effects"][k.split(".", 1)[1]] = v
        validate(data, source=source, origin=origin)
    for bad, fragment in [("bubbles", "unknown effect 'bubbles'"), ("shifting+shifting", "given twice"),
                          ("sps+sps", "given twice"),
                          ("", "give 'default'"), ("default+shifting", "unknown effect 'default'")]:
        with pytest.raises(weirsph.SceneError, match=re.escape(fragment)):
            S.effect_keys(bad)


def test_study_with_an_effects_axis_runs_each_variant_and_tables_it(tmp_path):
    """Shifting off and on as an axis: each variant in its own run directory with its keys set,
    the CSV's and the table's effects column, the figure's markers, and the study's settings."""
    with matplotlib.rc_context({"savefig.bbox": "standard"}):
        res = S.run_study(tmp_path, cases=["tank"], resolutions={"tank": [10]}, corrections=[True],
                          integrators=["rk4"], t_star=0.5, effects=["default", "shifting", "tensile+shifting"],
                          serial=True, progress=False, stream=io.StringIO())
    assert not res.failed
    names = ["tank/res10_correction-on_rk4", "tank/res10_correction-on_rk4_effects-shifting",
             "tank/res10_correction-on_rk4_effects-shifting+tensile"]
    assert [r["run"] for r in res.runs] == names
    drifts = []
    for name, shifting, tensile in zip(names, (False, True, True), (False, False, True)):
        effects = weirsph.Result(tmp_path / name).scene["effects"]
        assert effects["particle_shifting"] is shifting and effects["tensile_instability_control"] is tensile
        drifts.append(next(r["value"] for r in res.rows if r["run"] == name and r["metric"] == "epot_drift"))
    assert drifts[0] != drifts[1]  # the shift moved the particles: another state, another drift
    rows = _csv(tmp_path / "study.csv")
    assert [r["effects"] for r in rows if r["metric"] == "epot_drift"] == ["default", "shifting", "shifting+tensile"]
    md = res.markdown
    heads = [c.strip() for c in next(line for line in md.splitlines() if line.startswith("| H/dx")).strip("|").split("|")]
    assert heads[:4] == ["H/dx", "correction", "integrator", "effects"]
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in md.splitlines()
             if line.startswith("| 10 ")]
    assert sorted(c[3] for c in cells) == ["default", "shifting", "shifting+tensile"]
    settings = json.loads((tmp_path / "study.json").read_text(encoding="utf-8"))["accuracy_cost"]
    assert settings["effects"] == {"default": {}, "shifting": {"effects.particle_shifting": True},
                                   "shifting+tensile": {"effects.particle_shifting": True,
                                                        "effects.tensile_instability_control": True}}
    # two panels (the drift and the speed) and a legend of the three variants and the front in
    # two columns: 9.2 x (3.6 + 0.2 + 2 x 0.2) in at 90 dpi
    data = (tmp_path / "study.png").read_bytes()
    assert data[:8] == PNG_MAGIC
    width, height = struct.unpack(">II", data[16:24])
    assert abs(width - 9.2 * 90) <= 1 and abs(height - 4.2 * 90) <= 1, (width, height)
    # the default variant is the run without the axis: a study without it finds it finished
    again = S.run_study(tmp_path, cases=["tank"], resolutions={"tank": [10]}, corrections=[True],
                        integrators=["rk4"], t_star=0.5, serial=True, progress=False, stream=io.StringIO())
    assert [r["resumed"] for r in again.runs] == [True]


def test_overrides_reach_every_run_after_the_study_s_own_keys(tmp_path):
    """--set on the built-in cases: a key the study does not set (the density limit) and one it
    does (the integrator's Courant number follows it), in every run and in study.json; the
    study's own axis values stay the study's."""
    res = S.run_study(tmp_path, cases=["tank"], resolutions={"tank": [10]}, corrections=[True],
                      integrators=["rk4"], t_star=0.2, effects=["default", "shifting"],
                      overrides=[("stability.max_density_deviation", 0.08), ("courant", 0.3)],
                      serial=True, progress=False, stream=io.StringIO())
    assert not res.failed and len(res.runs) == 2
    for r in res.runs:
        run = weirsph.Result(tmp_path / r["run"])
        assert run.scene["stability"]["max_density_deviation"] == 0.08 and run.scene["courant"] == 0.3
        assert run.scene["resolution"] == 10 and run.scene["integrator"] == "rk4"
    settings = json.loads((tmp_path / "study.json").read_text(encoding="utf-8"))["accuracy_cost"]
    assert settings["set"] == {"stability.max_density_deviation": 0.08, "courant": 0.3}
    # other overrides are other scenes: the runs are run again, not read
    again = S.run_study(tmp_path, cases=["tank"], resolutions={"tank": [10]}, corrections=[True],
                        integrators=["rk4"], t_star=0.2, overrides=[("courant", 0.3)], serial=True, progress=False,
                        stream=io.StringIO())
    assert [r["resumed"] for r in again.runs] == [False]
    with pytest.raises(weirsph.SceneError, match="no_such_key"):
        S.study_tasks(tmp_path / "never", cases=["tank"], resolutions={"tank": [10]}, overrides=[("no_such_key", 1)])
    # a mapping serves as well as pairs
    tasks = S.study_tasks(tmp_path / "never", cases=["tank"], resolutions={"tank": [10]}, corrections=[True],
                          integrators=["rk4"], overrides={"courant": 0.3})
    assert tasks[0].scene["courant"] == 0.3


@pytest.mark.parametrize("key, owner", [
    ("resolution", "the resolutions"), ("hydrostatic_correction", "the corrections"),
    ("effects.hydrostatic_correction", "the corrections"), ("integrator", "the integrators"),
    ("particle_shifting", "the effects variant 'shifting'"), ("t_end", "the tank's t*"),
])
def test_an_override_of_a_key_the_study_sets_is_refused(key, owner, tmp_path):
    """An override of the study's own keys would run another scene than the one its row and
    its directory name (a bare effect name is effects.<name>, as for 'weirsph run')."""
    with pytest.raises(weirsph.SceneError, match=re.escape(f"--set {key}: the study sets it itself ({owner})")):
        S.run_study(tmp_path / "never", cases=["tank"], resolutions={"tank": [10]}, effects=["default", "shifting"],
                    overrides=[(key, 12)], serial=True, progress=False, stream=io.StringIO())
    assert not (tmp_path / "never").exists()
    with pytest.raises(weirsph.SceneError, match=re.escape("the drain case")):
        S.study_tasks(tmp_path / "never", cases=["drain"], resolutions={"drain": [10]}, overrides=[("t_end", 1.0)])
    with pytest.raises(weirsph.SceneError, match="effects None"):
        S.study_tasks(tmp_path / "never", cases=["tank"], effects=None)


def test_two_effect_names_setting_one_key_are_refused(monkeypatch):
    monkeypatch.setitem(S.EFFECT_CHOICES, "smagorinsky", {"effects.turbulence": "sps"})
    with pytest.raises(weirsph.SceneError, match="'sps' and 'smagorinsky' both set effects.turbulence"):
        S.effect_keys("sps+smagorinsky")


# ---------------------------------------------------------------------------- the measurements
class _FakeDrain:
    """What drain_figures reads of a draining_tank run: scene, parameters and the level gauge."""

    def __init__(self, t, level):
        self.scene = {"weir": {"bed": 0.0, "height": 0.4}, "fluid": [{"x": [0.0, 1.0], "z": [0.0, 0.5]}]}
        self.parameters = {"gx": 0.0, "gz": -9.81}
        self.series = {"time": t, "level": level}


def test_drain_figures_average_out_the_sloshing_and_time_the_head():
    L, w, delta = 1.0, 0.4, 0.1
    period = sloshing_period(L, w)
    assert period == pytest.approx(1.2275, abs=1e-3)  # docs/accuracy_cost.md: 1.23 s
    t = np.arange(0.0, 8.0 + 1e-9, 0.01)
    slosh = 0.01 * np.sin(2 * np.pi * t / period)  # a 1 cm sloshing wave, as large as 0.1 delta
    t_gamma = draining_tank_time(0.2 * delta, L, w, delta)
    exact = S.drain_figures(_FakeDrain(t, w + draining_tank_head(t, L, w, delta) + slosh))
    assert exact["t_head_gamma"] == pytest.approx(t_gamma) and exact["sloshing_period_s"] == pytest.approx(period)
    # averaged over a period, the wave is gone; what is left is the averaging of a convex curve,
    # the floor of both errors: +0.6 % and 0.5 mm for a run that followed Gamma exactly
    assert 0 < exact["t_head_error"] < 0.01
    assert exact["head_rms_m"] < 6e-4
    assert abs(exact["t_head_sph_unaveraged"] - t_gamma) > 0.05  # a 0.1 s mean keeps the wave's effect
    # a tank draining 10 % slower: the head's time 10 % late, and an RMS well above the exact one's
    slow = S.drain_figures(_FakeDrain(t, w + draining_tank_head(t / 1.1, L, w, delta) + slosh))
    assert slow["t_head_error"] == pytest.approx(0.1, abs=0.01)
    assert slow["head_rms_m"] > 4 * exact["head_rms_m"]
    # a head that stays above 0.2 delta has no time, and no error
    stuck = S.drain_figures(_FakeDrain(t, np.full_like(t, w + 0.5 * delta)))
    assert math.isnan(stuck["t_head_sph"]) and math.isnan(stuck["t_head_error"])
    assert stuck["head_end_m"] == pytest.approx(0.5 * delta)


def test_weir_and_drain_cases_end_to_end(tmp_path, monkeypatch):
    # short runs: the measurements' plumbing, not their physics (a weir far from steady)
    monkeypatch.setitem(S.CASES["weir"].fixed, "t_end", 0.15)
    monkeypatch.setitem(S.CASES["drain"].fixed, "t_end", 0.3)
    res = S.run_study(tmp_path, cases=["weir", "drain"], resolutions={"weir": [14], "drain": [10]},
                      corrections=[True], integrators=["symplectic"], serial=True, progress=False,
                      stream=io.StringIO())
    assert not res.failed
    got = {(r["case"], r["metric"]): r for r in res.rows}
    assert list(got) == [("weir", "rms_upper"), ("weir", "rms_lower"), ("weir", "q_error"),
                         ("drain", "t_head_error"), ("drain", "head_rms_m")]
    assert {k[1]: r["unit"] for k, r in got.items()} == {"rms_upper": "h0", "rms_lower": "h0", "q_error": "fraction",
                                                         "t_head_error": "fraction", "head_rms_m": "m"}
    q = got[("weir", "q_error")]
    assert q["value"] == pytest.approx(q["q_up"] / 0.203 - 1.0) and q["error"] == abs(q["value"])
    assert math.isfinite(got[("weir", "rms_upper")]["value"])
    # 0.3 s of draining: the head is nowhere near 0.2 delta, so only the RMS is an error
    assert math.isnan(got[("drain", "t_head_error")]["value"]) and not got[("drain", "t_head_error")]["pareto"]
    assert 0 < got[("drain", "head_rms_m")]["value"] < 0.05
    rows = _csv(tmp_path / "study.csv")
    assert [(r["case"], r["metric"]) for r in rows] == list(got)
    md = (tmp_path / "study.md").read_text(encoding="utf-8")
    assert "Sharp-crested weir" in md and "Draining tank" in md and "t* =" not in md
    assert (tmp_path / "study.png").read_bytes()[:8] == PNG_MAGIC


# ---------------------------------------------------------------------------- the command line
def test_command_line_study(tmp_path):
    out = tmp_path / "cli"
    proc = run_cli("study", "accuracy-cost", "--cases", "tank", "--resolutions", "10", "--t-star", "0.3",
                   "--corrections", "on", "--integrators", "symplectic", "rk4", "--serial", "--no-progress", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "t* = 0.3" in proc.stdout and str(out / "study.png") in proc.stdout
    rows = _csv(out / "study.csv")
    assert [(r["resolution"], r["correction"], r["integrator"], r["effects"]) for r in rows
            if r["metric"] == "epot_drift"] == [("10.0", "true", "symplectic", "default"), ("10.0", "true", "rk4", "default")]
    # the effects axis from the command line
    out = tmp_path / "cli_effects"
    proc = run_cli("study", "accuracy-cost", "--cases", "tank", "--resolutions", "10", "--t-star", "0.3",
                   "--corrections", "on", "--integrators", "rk4", "--effects", "default", "shifting", "--serial",
                   "--no-progress", "--out", out)
    assert proc.returncode == 0, proc.stderr
    rows = _csv(out / "study.csv")
    assert [r["effects"] for r in rows if r["metric"] == "largest_speed"] == ["default", "shifting"]
    assert (out / "tank" / "res10_correction-on_rk4_effects-shifting" / "run.h5").is_file()
    # --set on the built-in cases from the command line
    out = tmp_path / "cli_set"
    proc = run_cli("study", "accuracy-cost", "--cases", "tank", "--resolutions", "10", "--t-star", "0.2",
                   "--corrections", "on", "--integrators", "rk4", "--set", "stability.max_density_deviation=0.08",
                   "--serial", "--no-progress", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "study.json").read_text(encoding="utf-8"))["accuracy_cost"]["set"] == \
        {"stability.max_density_deviation": 0.08}
    run = weirsph.Result(out / "tank" / "res10_correction-on_rk4")
    assert run.scene["stability"]["max_density_deviation"] == 0.08


@pytest.mark.parametrize("argv, fragment", [
    (["--cases", "pond"], "unknown case 'pond'"),
    (["--resolutions", "0"], "'0' is not an H/dx > 0"),
    (["--resolutions", "tank=20,x"], "'x' is not an H/dx > 0"),
    (["--resolutions", "pond=20"], "unknown case 'pond'"),
    (["--cases", "tank", "--resolutions", "weir=40"], "case 'weir' is not among the cases run"),
    (["--t-star", "-1"], "--t-star: expected a finite number > 0"),
    (["--cases", "drain", "--t-star", "5"], "only the tank case has a t*"),
    (["--integrators", "euler"], "unknown integrator 'euler'"),
    (["--corrections", "maybe"], "invalid choice: 'maybe'"),
    (["--effects", "bubbles"], "unknown effect 'bubbles'"),
    (["--cases", "tank", "--set", "resolution"], "expected KEY=VALUE"),
    (["--cases", "tank", "--set", "resolution=30"], "--set resolution: the study sets it itself"),
    (["--cases", "tank", "--set", "stability.max_density_deviation=-1"], "max_density_deviation"),
    (["--cases", "tank", "--measure", "head"], "--measure goes with --scene"),
    (["--effects", "default", "sps+turbulence"], "unknown effect 'turbulence'"),
    (["--scene", "hydrostatic_tank", "--resolutions", "10", "12", "14", "--effects", "shifting"],
     "--effects goes with the built-in cases"),
    (["--serial", "--workers", "2"], "not allowed with argument"),
    (["--cases", "tank", "--resolutions", "2"], "thickness 0.2 m is smaller than the particle spacing"),
])
def test_bad_arguments_are_refused_before_anything_is_written(argv, fragment, tmp_path):
    out = tmp_path / "never"
    proc = run_cli("study", "accuracy-cost", "--out", out, *argv)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("weirsph: error:"), proc.stderr
    assert fragment in lines[0], lines[0]
    if "H/dx = 2," in lines[0] or "particle spacing" in lines[0]:
        assert re.search(r"study run \(tank, H/dx = 2,", lines[0])  # names the run
    assert not out.exists()


def test_study_without_a_study_name_or_out_is_refused(tmp_path):
    proc = run_cli("study")
    assert proc.returncode == 2 and "accuracy-cost" in proc.stderr
    proc = run_cli("study", "accuracy-cost")
    assert proc.returncode == 2 and "--out" in proc.stderr
