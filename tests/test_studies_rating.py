"""The rating curve of the sharp-crested weir (weirsph.studies.rating): its scenes impose q and
leave the level free, the apex fit, and the command on two heads run briefly."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

import weirsph
from helpers import PNG_MAGIC, run_cli
from weirsph.hydraulics import discharge_coefficient, rehbock_discharge
from weirsph.studies.rating import HEADS, envelope_apex, measure_rating, rating_scene, rating_table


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
    with open(out / "summary.csv", encoding="utf-8") as fh:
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
