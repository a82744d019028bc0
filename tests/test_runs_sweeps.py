"""Sweeps as data (weirsph.runs.sweeps, weirsph.runs.naming): the sweep file and the command line,
product and zip, --axis values, run names, bad tables and runs refused before anything is
written, and the summary table and figure of a tiny 2 x 2 sweep."""

from __future__ import annotations

import csv
import textwrap

import pytest

import weirsph
from helpers import PNG_MAGIC, TINY_SWEEP, run_cli
from weirsph import runs as S


def test_summary_table_and_plot(serial_sweep):
    out = serial_sweep.out
    names = sorted(p.name for p in serial_sweep.files)
    assert names == ["summary.csv", "summary.md", "summary.png"]
    with open(out / "summary.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["run"] for r in rows] == [
        "resolution=10_hydrostatic_correction=true", "resolution=10_hydrostatic_correction=false",
        "resolution=12_hydrostatic_correction=true", "resolution=12_hydrostatic_correction=false",
    ]
    assert all(r["status"] == "complete" and r["error"] == "" for r in rows)
    assert {"resolution", "hydrostatic_correction", "steps", "particles", "wall_s", "drift_percent"} <= rows[0].keys()
    md = (out / "summary.md").read_text(encoding="utf-8").splitlines()
    assert md[2].startswith("| run | resolution | hydrostatic_correction | status |") and len(md) == 4 + 4
    assert (out / "summary.png").read_bytes()[:8] == PNG_MAGIC
    # the correction keeps the tank's E_pot put: the table shows it
    drift = {(int(r["resolution"]), r["hydrostatic_correction"]): abs(float(r["drift_percent"])) for r in rows}
    assert drift[(10, "true")] < drift[(10, "false")]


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
    """), encoding="utf-8")
    a = run_cli("sweep", sweep, "--out", tmp_path / "a", "--serial")
    b = run_cli("sweep", "hydrostatic_tank", "--axis", "resolution=10,12", "--axis", "effects.wall_repulsion=true,false",
                "--zip", "--set", "t_end=0.02", "--out", tmp_path / "b", "--serial")
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    ra = (tmp_path / "a" / "summary.csv").read_text(encoding="utf-8").splitlines()
    rb = (tmp_path / "b" / "summary.csv").read_text(encoding="utf-8").splitlines()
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
    names = [t.name for t in sw.tasks("x")]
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
