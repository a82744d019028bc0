"""Sweeps (weirsph.sweep) and the rating curve (weirsph.rating): a 2 x 2 sweep on a Dask
LocalCluster of 2 workers against the same runs one after another, restarts, failures, the
sweep file and command line, and the rating-curve scenes and measurements."""

from __future__ import annotations

import csv
import math
import textwrap

import numpy as np
import pytest

import weirsph
from helpers import PNG_MAGIC, run_cli
from weirsph import sweep as S
from weirsph.hydraulics import discharge_coefficient, rehbock_discharge
from weirsph.rating import HEADS, envelope_apex, measure_rating, rating_scene, rating_table

#: the tiny 2 x 2 sweep: the tank at H/dx = 10 and 12, correction on and off, 0.05 s
TINY = {
    "name": "tiny",
    "scene": "hydrostatic_tank",
    "set": {"t_end": 0.05, "output_interval": 0.025},
    "axes": {"resolution": [10, 12], "hydrostatic_correction": [True, False]},
}
#: columns that differ between two runs of the same scene (wall-clock time) or say how a row was had
VOLATILE = ("wall_s", "resumed")


def _same(rows_a, rows_b):
    assert [r["run"] for r in rows_a] == [r["run"] for r in rows_b]
    for a, b in zip(rows_a, rows_b):
        ka = {k: v for k, v in a.items() if k not in VOLATILE}
        kb = {k: v for k, v in b.items() if k not in VOLATILE}
        assert ka.keys() == kb.keys()
        for k in ka:
            if isinstance(ka[k], float) and math.isnan(ka[k]):
                assert math.isnan(kb[k]), k
            else:
                assert ka[k] == kb[k], (a["run"], k, ka[k], kb[k])


@pytest.fixture(scope="module")
def serial_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    return S.run_sweep(TINY, out, serial=True, progress=False)


# ---------------------------------------------------------------------------- Dask against serial
def test_two_workers_give_the_same_results_as_one_run_after_another(serial_sweep, tmp_path):
    pytest.importorskip("distributed")
    res = S.run_sweep(TINY, tmp_path, workers=2, progress=False)
    assert len(res.rows) == 4 and not res.failed
    assert all(not r["resumed"] for r in res.rows)
    _same(res.rows, serial_sweep.rows)
    # the runs themselves agree to the last bit, every series and the last frame
    for r in res.rows:
        a = weirsph.Result(tmp_path / r["run"])
        b = weirsph.Result(serial_sweep.out / r["run"])
        assert a.series.keys() == b.series.keys()
        for k in a.series:
            np.testing.assert_array_equal(a.series[k], b.series[k], err_msg=k)
        np.testing.assert_array_equal(a.frame(-1).p, b.frame(-1).p)
    # the axes went where they should
    for r in res.rows:
        prm = weirsph.Result(tmp_path / r["run"]).parameters
        assert prm["resolution"] == r["resolution"]
        assert bool(prm["hydrostatic_correction"]) == r["hydrostatic_correction"]


def test_summary_table_and_plot(serial_sweep):
    out = serial_sweep.out
    names = sorted(p.name for p in serial_sweep.files)
    assert names == ["summary.csv", "summary.md", "summary.png"]
    with open(out / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["run"] for r in rows] == [
        "resolution=10_hydrostatic_correction=true", "resolution=10_hydrostatic_correction=false",
        "resolution=12_hydrostatic_correction=true", "resolution=12_hydrostatic_correction=false",
    ]
    assert all(r["status"] == "complete" and r["error"] == "" for r in rows)
    assert {"resolution", "hydrostatic_correction", "steps", "particles", "wall_s", "drift_percent"} <= rows[0].keys()
    md = (out / "summary.md").read_text().splitlines()
    assert md[2].startswith("| run | resolution | hydrostatic_correction | status |") and len(md) == 4 + 4
    assert (out / "summary.png").read_bytes()[:8] == PNG_MAGIC
    # the correction keeps the tank's E_pot put: the table shows it
    drift = {(int(r["resolution"]), r["hydrostatic_correction"]): abs(float(r["drift_percent"])) for r in rows}
    assert drift[(10, "true")] < drift[(10, "false")]


def test_an_existing_scheduler_is_used_unchanged(serial_sweep, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                                  host="127.0.0.1") as cluster, distributed.Client(cluster) as client:
        proc = run_cli("sweep", "hydrostatic_tank", "--axis", "resolution=10,12", "--axis",
                       "hydrostatic_correction=true,false", "--set", "t_end=0.05", "--set", "output_interval=0.025",
                       "--out", tmp_path, "--scheduler", cluster.scheduler_address, "--no-progress", timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert len(client.scheduler_info()["workers"]) == 1  # still there, not closed or scaled
    with open(tmp_path / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    with open(serial_sweep.out / "summary.csv") as fh:
        ref = list(csv.DictReader(fh))
    drop = ("wall_s",)
    assert [{k: v for k, v in r.items() if k not in drop} for r in rows] == \
        [{k: v for k, v in r.items() if k not in drop} for r in ref]


# ---------------------------------------------------------------------------- restarts
def test_restarted_sweep_skips_finished_runs(serial_sweep, tmp_path):
    import shutil

    out = tmp_path / "again"
    shutil.copytree(serial_sweep.out, out)
    gone = out / serial_sweep.rows[1]["run"]
    shutil.rmtree(gone)
    stamps = {r["run"]: (out / r["run"] / "run.h5").stat().st_mtime_ns
              for r in serial_sweep.rows if (out / r["run"]).exists()}
    res = S.run_sweep(TINY, out, serial=True, progress=False)
    resumed = {r["run"]: r["resumed"] for r in res.rows}
    assert resumed == {r["run"]: r["run"] != gone.name for r in serial_sweep.rows}
    for name, stamp in stamps.items():
        assert (out / name / "run.h5").stat().st_mtime_ns == stamp  # not touched
    _same(res.rows, serial_sweep.rows)
    # a changed scene is a different run: it runs again
    changed = {**TINY, "set": {**TINY["set"], "t_end": 0.04}}
    res = S.run_sweep(changed, out, serial=True, progress=False)
    assert not any(r["resumed"] for r in res.rows)
    assert all(abs(r["time_s"] - 0.04) < 1e-9 for r in res.rows)


# ---------------------------------------------------------------------------- failures
FOUNTAIN = 'fluid[0].velocity'  # water thrown upwards at 4 m/s leaves the tank's domain: unstable


def test_failing_run_is_reported_and_the_rest_finish(tmp_path):
    pytest.importorskip("distributed")
    sweep = tmp_path / "fail.toml"
    sweep.write_text(textwrap.dedent(f"""
        name = "fail"
        scene = "hydrostatic_tank"
        [set]
        resolution = 10
        t_end = 0.3
        output_interval = 0.1
        [axes]
        "{FOUNTAIN}" = [[0.0, 0.0], [0.0, 4.0], [0.0, -0.1]]
    """))
    out = tmp_path / "out"
    proc = run_cli("sweep", sweep, "--out", out, "--workers", "2", "--no-progress", timeout=300)
    assert proc.returncode == 4, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert "1 of 3 runs failed" in proc.stderr
    with open(out / "summary.csv") as fh:
        rows = {r[FOUNTAIN]: r for r in csv.DictReader(fh)}
    assert rows["0,4"]["status"] == "unstable" and "left the domain" in rows["0,4"]["error"]
    for ok in ("0,0", "0,-0.1"):
        assert rows[ok]["status"] == "complete" and rows[ok]["error"] == ""
        assert abs(float(rows[ok]["time_s"]) - 0.3) < 1e-9
    assert "unstable" in (out / "summary.md").read_text()
    # restarted: the failed run is tried again, the finished ones are not
    proc = run_cli("sweep", sweep, "--out", out, "--serial", "--no-progress", timeout=300)
    assert proc.returncode == 4
    assert proc.stderr.count("finished before, not run again") == 2
    assert "unstable" in proc.stderr


# ---------------------------------------------------------------------------- sweep as data
def test_sweep_file_and_command_line_agree(tmp_path):
    sweep = tmp_path / "s.toml"
    sweep.write_text(textwrap.dedent("""
        scene = "hydrostatic_tank"
        combine = "zip"
        [set]
        t_end = 0.02
        [axes]
        resolution = [10, 12]
        [axes.effects]
        wall_repulsion = [true, false]
    """))
    a = run_cli("sweep", sweep, "--out", tmp_path / "a", "--serial")
    b = run_cli("sweep", "hydrostatic_tank", "--axis", "resolution=10,12", "--axis", "effects.wall_repulsion=true,false",
                "--zip", "--set", "t_end=0.02", "--out", tmp_path / "b", "--serial")
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    ra = (tmp_path / "a" / "summary.csv").read_text().splitlines()
    rb = (tmp_path / "b" / "summary.csv").read_text().splitlines()
    assert len(ra) == 3 and ra[0] == rb[0]
    assert [r.split(",")[:4] for r in ra] == [r.split(",")[:4] for r in rb]
    assert ra[1].startswith("resolution=10_effects.wall_repulsion=true,10,true,complete")
    assert "| resolution=12_effects.wall_repulsion=false | 12 | false | complete |" in a.stdout


def test_points_product_and_zip():
    sw = S.sweep_from_dict({"scene": "hydrostatic_tank", "axes": {"resolution": [10, 20], "courant": [0.4, 0.5]}})
    assert sw.points() == [{"resolution": 10, "courant": 0.4}, {"resolution": 10, "courant": 0.5},
                           {"resolution": 20, "courant": 0.4}, {"resolution": 20, "courant": 0.5}]
    sw.combine = "zip"
    assert sw.points() == [{"resolution": 10, "courant": 0.4}, {"resolution": 20, "courant": 0.5}]


def test_parse_axis():
    assert S.parse_axis("resolution=20,30") == ("resolution", [20, 30])
    assert S.parse_axis("hydrostatic_correction=true,false") == ("hydrostatic_correction", [True, False])
    assert S.parse_axis("domain.x=[-0.2,1.4],[-0.2,1.8]") == ("domain.x", [[-0.2, 1.4], [-0.2, 1.8]])
    assert S.parse_axis("fluid[0].start = rehbock, still") == ("fluid[0].start", ["rehbock", "still"])
    with pytest.raises(weirsph.SceneError, match="KEY=V1,V2"):
        S.parse_axis("resolution")


def test_run_names_are_file_safe_and_unique():
    assert S.run_name({"resolution": 20, "hydrostatic_correction": False}) == "resolution=20_hydrostatic_correction=false"
    assert S.run_name({"fluid[0].velocity": [0.0, 4.0]}) == "fluid_0_.velocity=0,4"
    long = S.run_name({"x": list(range(100))})
    assert len(long) <= 100 and "/" not in long
    sw = S.sweep_from_dict({"scene": "hydrostatic_tank", "set": {"t_end": 0.01},
                            "axes": {"courant": [0.5, 0.50]}, "combine": "zip"})
    names = [t["name"] for t in sw.tasks("x")]
    assert len(set(names)) == 2


@pytest.mark.parametrize("table, fragment", [
    ({"scene": "hydrostatic_tank", "axes": {"colour": [1, 2]}}, "unknown scene key 'colour'"),
    ({"scene": "hydrostatic_tank", "axes": {"resolution": 20}}, "non-empty array"),
    ({"scene": "hydrostatic_tank", "axes": {"resolution": [10, 20], "courant": [0.5]}, "combine": "zip"},
     "one length"),
    ({"scene": "hydrostatic_tank", "axes": {"resolution": [10]}, "combine": "all"}, "'product' or 'zip'"),
    ({"scene": "hydrostatic_tank", "axis": {"resolution": [10]}}, "unknown key 'axis'"),
    ({"axes": {"resolution": [10]}}, "'scene'"),
])
def test_bad_sweep_tables_are_refused(table, fragment):
    with pytest.raises(weirsph.SceneError, match=fragment):
        S.sweep_from_dict(table)


def test_bad_run_is_refused_before_anything_is_written(tmp_path):
    d = tmp_path / "never"
    proc = run_cli("sweep", "hydrostatic_tank", "--axis", "resolution=20,2", "--out", d, "--serial")
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("weirsph: error: sweep run (resolution = 2)"), proc.stderr
    assert not d.exists()
    proc = run_cli("sweep", "hydrostatic_tank", "--out", d)
    assert proc.returncode == 2 and "--axis" in proc.stderr and not d.exists()
    proc = run_cli("sweep", "hydrostatic_tank", "--axis", "resolution=20", "--out", d, "--serial", "--workers", "2")
    assert proc.returncode == 2 and "not allowed with" in proc.stderr


def test_cluster_shape():
    assert S.cluster_shape(4, cores=2) == (2, 1)   # one single-threaded worker per core
    assert S.cluster_shape(1, cores=2) == (1, 2)   # no idle worker: the run may take both cores
    assert S.cluster_shape(6, workers=1, cores=4) == (1, 4)
    assert S.cluster_shape(6, workers=3, cores=16) == (3, 5)


# ---------------------------------------------------------------------------- rating curve
@pytest.mark.parametrize("ratio", HEADS)
def test_rating_scenes_impose_q_and_leave_the_level_free(ratio):
    data = rating_scene(ratio)
    sc = weirsph.load_scene(data)
    w, h0 = 0.3, 0.3 * ratio
    assert sc["inflow"]["depth"] == "measured"           # never both imposed
    assert sc["inflow"]["discharge"] == pytest.approx(rehbock_discharge(h0, w))
    assert sc["fluid"][0]["start"] == "rehbock"
    assert sc["weir"]["bed"] + sc["weir"]["height"] == 0.0  # crest at z = 0: the gauge reads h0
    assert (w / sc.dx) == pytest.approx(round(w / sc.dx))  # the bed on a lattice line
    assert 7.0 <= h0 / sc.dx <= 9.0                       # the default resolution h0/dx = 8
    gauge = next(p for p in sc["probe"] if p["name"] == "h_up")
    assert 3.0 <= -gauge["x"] / h0 <= 4.0                 # the standard gauge distance
    assert sc["inflow"]["x"] <= gauge["x"] - 2 * h0 + 0.5 * sc.dx  # 2 h0 from the inflow, to the nearest dx
    assert sc["steady_stop"]["level"] == "h_up"


def test_envelope_apex_finds_the_vertex():
    X = np.linspace(-0.5, 1.5, 21)
    Z = 0.11 - 2.0 * (X - 0.27) ** 2
    Z[X < 0] = np.nan
    x, z = envelope_apex(X, Z)
    assert x == pytest.approx(0.27, abs=1e-9) and z == pytest.approx(0.11, abs=1e-9)
    assert all(math.isnan(v) for v in envelope_apex(X, np.full_like(X, np.nan)))


def test_rating_curve_command(tmp_path):
    """Two heads run briefly (not to steady state): the table, CSV and figure are written."""
    out = tmp_path / "rc"
    proc = run_cli("rating-curve", "--out", out, "--heads", "1.0", "1.5", "--t-end", "0.4", "--serial",
                   timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "| h0/w target | h0/w | h0/dx |" in proc.stdout
    assert "not steady at t_end" in proc.stdout
    assert (out / "rating_curve.png").read_bytes()[:8] == PNG_MAGIC
    with open(out / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["h0/w_target"]) for r in rows] == [1.0, 1.5]
    for r in rows:
        cd = float(r["Cd"])
        assert cd == pytest.approx(float(discharge_coefficient(float(r["q"]), float(r["h0_m"]))))
        assert 0 < cd < 1.2 and r["steady"] == "false"  # a start-up only: the nappe is still forming
    res = weirsph.Result(out / rows[0]["run"])
    again = measure_rating(res)
    assert again["Cd"] == pytest.approx(float(rows[0]["Cd"]), rel=1e-12)
    assert "| 1.00 |" in rating_table([{**again, "h0/w_target": 1.0, "status": "complete"}])
