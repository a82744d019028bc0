"""The command line around a run's answer: scenes --show, export with units, plot --figures,
the Rehbock start refused in its own terms, and the accuracy-cost ladder of a user's scene."""

from __future__ import annotations

import csv
import tomllib

import numpy as np
import pytest

import weirsph
from weirsph.cli import main


def test_scenes_show_prints_a_builtin_scene_that_loads(tmp_path, capsys):
    assert main(["scenes", "--show", "sharp_crested_weir"]) == 0
    text = capsys.readouterr().out
    assert tomllib.loads(text)["name"] == "sharp_crested_weir"
    path = tmp_path / "mine.toml"
    path.write_text(text, encoding="utf-8")
    assert weirsph.load_scene(str(path))["weir"]["height"] == 0.3
    assert main(["scenes", "--show", "no_such_scene"]) == 2
    assert "built-in scenes: bevelled_weir" in capsys.readouterr().err


def test_a_rehbock_head_beyond_the_domain_is_refused_in_those_terms(capsys):
    """q = 100 (litres meant, m^2/s read) needs a head of 6.2 m over the 0.3 m weir: the error
    names the head, the domain's top and the discharge, not a probe's span."""
    assert main(["run", "sharp_crested_weir", "--out", "unused", "--set", "inflow.discharge=100"]) == 2
    err = capsys.readouterr().err
    assert "q = 100 m^2/s" in err and "h0 = 6.242 m" in err and "domain's top z = 0.8 m" in err
    assert "nappe probe" not in err


@pytest.fixture(scope="module")
def short_gate_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("gate") / "run"
    assert main(["run", "sluice_gate", "--out", str(out), "--set", "t_end=0.1", "--set", "resolution=4"]) == 0
    return out


def test_export_writes_the_series_with_a_units_row(short_gate_run, tmp_path, capsys):
    assert main(["export", str(short_gate_run), "--out", str(tmp_path), "--frames"]) == 0
    rows = list(csv.reader((tmp_path / "series.csv").open(encoding="utf-8")))
    header, units = rows[0], rows[1]
    unit = dict(zip(header, units))
    assert unit["time"] == "s" and unit["y0"] == "m" and unit["q_down"] == "m^2/s" and unit["E_pot"] == "J/m"
    r = weirsph.Result(short_gate_run)
    assert len(rows) - 2 == r.series["time"].size
    # every sample's value as run.h5 holds it, to the bit (repr round-trips a float64; NaN empty)
    got = [row[header.index("y0")] for row in rows[2:]]
    want = r.series["y0"]
    assert all((g == "" and not np.isfinite(w)) or float(g) == w for g, w in zip(got, want))
    assert any(g != "" for g in got)
    frames = sorted((tmp_path / "frames").glob("frame_*.csv"))
    assert len(frames) == len(r)
    first = frames[0].read_text(encoding="utf-8").splitlines()
    assert first[0].startswith("# t = 0.0 s") and "0 fluid" in first[0]
    assert first[1] == "x,z,u,w,rho,p,kind" and first[2] == "m,m,m/s,m/s,kg/m^3,Pa,-"
    assert r.kind_codes.startswith("0 fluid") and r.series_units["q_down"] == "m^2/s"


def test_plot_figures_draws_what_it_can_and_names_the_rest(short_gate_run, tmp_path, capsys):
    assert main(["plot", str(short_gate_run), "--out", str(tmp_path), "--figures", "discharges", "energy_drift",
                 "nappe_profiles"]) == 0
    cap = capsys.readouterr()
    assert [p.rsplit("/", 1)[-1] for p in cap.out.split()] == ["discharges.png"]
    assert "energy_drift not drawn" in cap.err and "closed scenes" in cap.err
    assert "nappe_profiles not drawn" in cap.err


def test_accuracy_cost_of_the_users_scene(tmp_path, capsys):
    """Three short runs of the user's scene: the ladder's table, report and figure, the
    quantity found by its short name, the grid convergence index reported for the ladder."""
    path = tmp_path / "gate.toml"
    assert main(["scenes", "--show", "sluice_gate"]) == 0
    path.write_text(capsys.readouterr().out, encoding="utf-8")
    out = tmp_path / "ladder"
    rc = main(["study", "accuracy-cost", "--scene", str(path), "--resolutions", "3", "4", "5", "--set",
               "t_end=0.08", "--measure", "levels.y0", "--serial", "--no-progress", "--out", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "# levels.y0 [m] over resolution" in text
    assert "grid convergence index" in text and "finest run" in text
    rows = list(csv.DictReader((out / "ladder.csv").open(encoding="utf-8")))
    assert [float(r["resolution"]) for r in rows] == [3.0, 4.0, 5.0]
    assert all(r["status"] == "complete" and float(r["cpu_s"]) > 0 for r in rows)
    assert (out / "ladder.png").stat().st_size > 10_000
    assert main(["study", "accuracy-cost", "--scene", str(path), "--resolutions", "3", "4", "5", "--set",
                 "t_end=0.08", "--measure", "no_such_thing", "--serial", "--no-progress", "--out", str(out)]) == 2
    assert "the runs report no such quantity" in capsys.readouterr().err
    assert main(["study", "accuracy-cost", "--scene", str(path), "--resolutions", "3", "4", "5", "--set",
                 "t_end=0.08", "--measure", "y0", "--serial", "--no-progress", "--out", str(out)]) == 2
    assert "levels.y0, structures.gate.y0" in capsys.readouterr().err
