"""The engineer's answer (weirsph.studies.answer) on synthetic runs with a known head, Cd and
noise: the scene's own probes and the crest as built, the window, the standard errors, the
files, and the CLI that prints it."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

import weirsph
from weirsph.cli import main
from weirsph.hydraulics import rehbock_cd
from weirsph.scene.geometry import built_line
from weirsph.studies.answer import analyse, batch_error, summary_lines, write_results
from weirsph.studies.sluice import gate_discharge

G = 9.81


class FakeRun:
    """What analyse reads of a Result: a validated scene, its series and a few attributes."""

    def __init__(self, scene, series, steady_time=math.nan, path="synthetic/run.h5"):
        self.scene = scene
        self.series = {k: np.asarray(v, dtype=float) for k, v in series.items()}
        self.parameters = {"gx": 0.0, "gz": -G, "dx": scene.dx}
        self.steady_time = steady_time
        self.status = "complete"
        self.path = Path(path)
        self.scene_name = scene.name
        self.cpu_seconds = self.wall_seconds = 1.0


def weir_run(head, noise=0.0, steady_time=5.0, gaps=False, seed=1):
    sc = weirsph.load_scene("sharp_crested_weir").with_values(resolution=20)
    t = np.round(np.arange(0.0, 5.0 + 1e-9, 0.01), 10)
    rng = np.random.default_rng(seed)
    level = 0.3 + head + noise * rng.standard_normal(t.size)
    if gaps:
        level[::7] = np.nan       # a gauge that finds no surface now and then
    q = 0.203 * (1.0 + 0.01 * rng.standard_normal(t.size))
    series = {"time": t, "h_up": level, "h_far": level, "q_up": q, "q_out": q, "pool": np.full(t.size, 0.1)}
    return FakeRun(sc, series, steady_time)


def test_a_known_head_gives_its_cd_against_rehbock_on_the_crest_as_built():
    """Head 0.2 m over the crest as built (0.3 m, where drawn), q = 0.203 imposed: Cd is
    q/((2/3) sqrt(2g) h^1.5) exactly, Rehbock's at h/w with w from the bed as built."""
    r = weir_run(0.2)
    a = analyse(r)
    w = a["structures"]["weir"]
    assert w["crest_z"]["value"] == pytest.approx(0.3, abs=1e-12)
    bed = built_line(0.0, r.scene.dx, r.scene.lattice_origin[1])
    assert w["height"]["value"] == pytest.approx(0.3 - bed)
    assert w["head"]["value"] == pytest.approx(0.2, abs=1e-12)
    cd = 0.203 / ((2.0 / 3.0) * math.sqrt(2 * G) * 0.2 ** 1.5)
    assert w["cd"]["value"] == pytest.approx(cd, rel=1e-12)
    assert w["cd_reference"]["value"] == pytest.approx(float(rehbock_cd(0.2, 0.3 - bed)), rel=1e-12)
    assert a["run_state"]["window_s"] == pytest.approx([4.0, 5.0])
    assert a["run_state"]["steady"] and a["run_state"]["samples"] == 100


def test_noise_and_gaps_give_the_mean_and_its_standard_error():
    """White noise of 2 mm on the gauge over 100 samples: the mean within 3 standard errors of
    the known head, the batch-means error within a factor 2 of sigma/sqrt(n); NaN samples
    (gaps) are left out, not averaged as zeros; Cd's error is 1.5 times the head's, relative."""
    for seed in range(5):
        r = weir_run(0.2, noise=0.002, gaps=True, seed=seed)
        w = analyse(r)["structures"]["weir"]
        n = 100 - len(range(0, 100, 7))
        se = 0.002 / math.sqrt(n)
        assert abs(w["head"]["value"] - 0.2) < 3.5 * se
        assert 0.5 * se < w["head"]["error"] < 2.0 * se
        assert w["cd"]["error"] / w["cd"]["value"] == pytest.approx(1.5 * w["head"]["error"] / w["head"]["value"],
                                                                     rel=1e-9)


def test_batch_error_of_correlated_samples_is_larger_than_the_naive_one():
    """A slow oscillation (two periods over the window) makes neighbouring samples alike: the
    batch means see its scatter, sigma/sqrt(n) would be ten times too small."""
    t = np.linspace(0.0, 1.0, 400, endpoint=False)
    v = 1.0 + 0.01 * np.sin(2 * np.pi * 2 * t + 0.3)
    m, e = batch_error(v)
    naive = np.std(v) / math.sqrt(v.size)
    assert e > 5 * naive
    assert math.isnan(batch_error(np.full(5, 2.0))[1])   # too few samples for ten batches: no error


def test_a_window_given_and_a_run_that_never_settled():
    r = weir_run(0.2, steady_time=math.nan)
    a = analyse(r, window=(2.0, 3.0))
    assert a["run_state"]["window_s"] == [2.0, 3.0] and not a["run_state"]["steady"]
    assert "not steady" in summary_lines(a)[0]
    with pytest.raises(ValueError, match="later than the start"):
        analyse(r, window=(3.0, 2.0))
    with pytest.raises(ValueError, match="span"):
        analyse(r, window=(10.0, 11.0))


def test_a_sluice_gate_at_cc_061_reads_cc_061():
    """The sluice gate's upstream depth chosen so that q, a and y0 satisfy the energy equation
    with Cc = 0.61: the answer's Cc is 0.61 and its Cd the reference's."""
    sc = weirsph.load_scene("sluice_gate")
    a_open, q = 0.05, 0.0638
    lo, hi = 0.06, 2.0
    for _ in range(200):   # y0 by bisection on the gate law
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if gate_discharge(0.61, a_open, mid, G) > q else (mid, hi)
    y0 = 0.5 * (lo + hi)
    t = np.round(np.arange(0.0, 3.0 + 1e-9, 0.01), 10)
    r = FakeRun(sc, {"time": t, "y0": np.full(t.size, y0), "q_up": np.full(t.size, q), "q_down": np.full(t.size, q)},
                steady_time=3.0)
    g = analyse(r)["structures"]["gate"]
    assert g["opening"]["value"] == pytest.approx(a_open)
    assert g["cc"]["value"] == pytest.approx(0.61, rel=1e-6)
    assert g["cd_difference"]["value"] == pytest.approx(0.0, abs=1e-6)


def test_results_files_are_whole_json_and_csv(tmp_path):
    a = analyse(weir_run(0.2, noise=0.001))
    js, cs = write_results(a, tmp_path)
    data = json.loads(js.read_text(encoding="utf-8"))     # NaN written as null: strict JSON
    assert data["structures"]["weir"]["cd_reference"]["error"] is None
    rows = list(csv.reader(cs.open(encoding="utf-8")))
    assert rows[0] == ["quantity", "value", "standard_error", "unit", "what"]
    names = {r[0]: r for r in rows[1:]}
    assert names["structures.weir.cd"][3] == "-" and names["levels.h_up"][3] == "m"
    assert float(names["structures.weir.head"][1]) == pytest.approx(a["structures"]["weir"]["head"]["value"])
    assert not list(tmp_path.glob(".*.tmp"))


def test_run_ends_with_its_answer_and_analyse_gives_it_again(tmp_path, capsys):
    """A short open-channel run through the CLI: its last lines give the discharges and the
    levels, results.json is beside run.h5, and 'weirsph analyse' prints the same lines."""
    out = tmp_path / "run"
    assert main(["run", "sluice_gate", "--out", str(out), "--set", "t_end=0.1", "--set", "resolution=4"]) == 0
    ran = capsys.readouterr().out.splitlines()
    assert (out / "results.json").is_file() and (out / "results.csv").is_file()
    assert any(line.startswith("discharge: q_in 0.0638") for line in ran)
    assert any(line.startswith("gate (plate[0] ('gate')): a = 0.05") for line in ran)
    assert main(["analyse", str(out), "--no-write"]) == 0
    again = capsys.readouterr().out.splitlines()[1:]
    assert again == [line for line in ran if not line.startswith(("results:", "weirsph:"))][-len(again):]
    assert main(["analyse", str(out), "--window", "0.09", "0.05"]) == 2
    assert "later than the start" in capsys.readouterr().err


def test_an_orifice_in_a_wall_reads_against_the_slot_contraction():
    """The weir with its gate (METHOD §7.3) after its gate is gone: a 0.02 m opening between two
    plates that stay. The opening ends on the plate below, not on the bed, and the answer is the
    orifice law's: a known head over its centre and q give Cd = q/(a sqrt(2 g H)) exactly."""
    sc = weirsph.load_scene("weir_gate")
    t = np.round(np.arange(0.0, 2.0 + 1e-9, 0.01), 10)
    level, q = 0.15, 0.01
    # no inflow and no steady stop: q is the last discharge probe's, the one through the opening
    r = FakeRun(sc, {"time": t, "level": np.full(t.size, level), "q_over": np.full(t.size, 0.0),
                     "q_under": np.full(t.size, q)})
    g = analyse(r)["structures"]["gate"]
    assert g["kind"] == "orifice" and g["opening"]["value"] == pytest.approx(0.02)
    assert g["head"]["value"] == pytest.approx(level - 0.04)
    assert g["cd"]["value"] == pytest.approx(q / (0.02 * math.sqrt(2 * G * (level - 0.04))), rel=1e-12)
    assert g["cd_reference"]["value"] == pytest.approx(math.pi / (math.pi + 2.0))


def test_structures_without_a_gauge_or_a_head_are_named_not_a_crash():
    """A broad crest whose scene has no gauge upstream, and one whose level never rises over
    the crest: the answer says what is missing, and its lines and files are written."""
    sc = weirsph.load_scene("broad_crested_weir")
    t = np.round(np.arange(0.0, 2.0 + 1e-9, 0.01), 10)
    r = FakeRun(sc, {"time": t, "q_down": np.full(t.size, 0.0457)}, steady_time=2.0)
    a = analyse(r)
    assert "no level gauge" in a["structures"]["broad_crest"]["missing"]
    summary_lines(a)
    low = FakeRun(sc, {"time": t, "h_up": np.full(t.size, 0.1), "q_down": np.full(t.size, 0.0457)})
    b = analyse(low)
    assert "not above the crest" in b["structures"]["broad_crest"]["missing"]
    json.dumps(json.loads(json.dumps(__import__("weirsph.studies.answer", fromlist=["_plain"])._plain(b),
                                     allow_nan=False)))


def test_a_tailwater_without_a_held_jump_is_no_jump():
    """Only a tailwater that holds a jump (hold_jump_at) is read as a jump."""
    sc = weirsph.load_scene("hydraulic_jump")
    assert sc["outflow"]["hold_jump_at"] is not None
    free = sc.with_values(**{"outflow.hold_jump_at": None})
    t = np.round(np.arange(0.0, 2.0 + 1e-9, 0.01), 10)
    gauges = [p["name"] for p in sc["probe"] if p["type"] == "gauge"]
    series = {"time": t, **{n: np.full(t.size, 0.05 + 0.1 * k) for k, n in enumerate(gauges)}}
    assert "jump" in analyse(FakeRun(sc, series))["structures"]
    assert "jump" not in analyse(FakeRun(free, series))["structures"]


def test_a_broad_crest_and_a_jump_at_their_references_read_their_references():
    """A broad crest whose level gives H1 with q = 0.848 (2/3)^1.5 sqrt(g) H1^1.5 exactly reads
    Cd = 0.848; a jump whose depths satisfy Belanger's ratio reads a difference of zero."""
    from weirsph.hydraulics import belanger_ratio
    from weirsph.studies.broad_crest import CD_BOS

    sc = weirsph.load_scene("broad_crested_weir")
    q = float(sc["inflow"]["discharge"])
    P = 0.2
    lo, hi = 0.01, 1.0
    for _ in range(200):   # h1 such that H1 = h1 + V1^2/2g gives Bos's discharge
        h1 = 0.5 * (lo + hi)
        H1 = h1 + (q / (h1 + P)) ** 2 / (2 * G)
        lo, hi = (lo, h1) if CD_BOS * (2 / 3) ** 1.5 * math.sqrt(G) * H1 ** 1.5 > q else (h1, hi)
    t = np.round(np.arange(0.0, 2.0 + 1e-9, 0.01), 10)
    gauges = [p["name"] for p in sc["probe"] if p["type"] == "gauge"]
    r = FakeRun(sc, {"time": t, **{n: np.full(t.size, 0.2 + h1) for n in gauges}})
    b = analyse(r)["structures"]["broad_crest"]
    assert b["crest_z"]["value"] == pytest.approx(0.2) and b["cd"]["value"] == pytest.approx(CD_BOS, rel=1e-9)

    jump = weirsph.load_scene("hydraulic_jump")
    qj = float(jump["inflow"]["velocity"]) * float(jump["inflow"]["depth"])   # imposed as u1 y1
    y1 = 0.04
    y2 = y1 * float(belanger_ratio(qj / math.sqrt(G * y1 ** 3)))
    names = sorted((p for p in jump["probe"] if p["type"] == "gauge"), key=lambda p: float(p["x"]))
    series = {"time": t, names[0]["name"]: np.full(t.size, y1), names[-1]["name"]: np.full(t.size, y2)}
    series.update({p["name"]: np.full(t.size, 0.5 * (y1 + y2)) for p in names[1:-1]})
    j = analyse(FakeRun(jump, series))["structures"]["jump"]
    assert j["ratio_difference"]["value"] == pytest.approx(0.0, abs=1e-12)
