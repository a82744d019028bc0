"""The run file (HDF5 layout, XDMF index), interrupted runs and refusals that leave files alone."""

from __future__ import annotations

import hashlib
import math
import os
import shutil
import signal
import subprocess
import time
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest

import weirsph
from helpers import ENV, signals_as_from_a_terminal, weirsph_cmd
from weirsph.io.output import FRAME_FIELDS, RunFileError
from weirsph.particles import FLUID

RES, T_END, OUT_DT = 10, 0.05, 0.01  # 200 fluid particles, about 65 steps




def cli(*args, timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run(weirsph_cmd() + [str(a) for a in args], capture_output=True, text=True, env=ENV,
                          timeout=timeout)


def assert_one_error_line(proc, *fragments):
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("weirsph: error: "), proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    for frag in fragments:
        assert frag in lines[0], lines[0]


@pytest.fixture(scope="module")
def tank_run(tmp_path_factory):
    """One short hydrostatic-tank run written through the Python API (single thread)."""
    out = tmp_path_factory.mktemp("tank")
    before = weirsph.set_threads(None)
    try:
        scene = weirsph.load_scene("hydrostatic_tank", resolution=RES, t_end=T_END, output_interval=OUT_DT,
                                   series_interval=0.0025)
        result = weirsph.run(scene, out, threads=1, progress=False, quiet=True)
    finally:
        weirsph.set_threads(before)
    return out, result


# ---------------------------------------------------------------------------- layout
def test_run_file_layout(tank_run):
    out, _ = tank_run
    dx = 0.5 / RES
    with h5py.File(out / "run.h5", "r") as f:
        assert f.attrs["format"] == "weirsph-run"
        assert int(f.attrs["version"]) == 1
        assert f.attrs["status"] == "complete"
        assert f.attrs["scene_name"] == "hydrostatic_tank"
        assert "particle-steps/s" in f.attrs["summary"]

        given = tomllib.loads(f["scene"].attrs["toml"])
        resolved = tomllib.loads(f["scene"].attrs["resolved_toml"])
        assert given["resolution"] == 20  # the scene as written in the built-in file
        assert resolved["resolution"] == RES and resolved["t_end"] == T_END  # after the overrides
        assert weirsph.scene.validate(resolved).data == weirsph.load_scene(
            "hydrostatic_tank", resolution=RES, t_end=T_END, output_interval=OUT_DT, series_interval=0.0025
        ).data

        prm = dict(f["parameters"].attrs)
        assert prm["dx"] == pytest.approx(dx, rel=1e-15)
        assert prm["c0"] == pytest.approx(10 * math.sqrt(2 * 9.81 * 0.5), rel=1e-12)
        assert prm["resolution"] == RES and prm["t_end"] == T_END
        assert prm["n_fluid"] == 200
        assert bool(prm["hydrostatic_correction"]) is True
        assert "hydrostatic_correction" in str(prm["effects"]).split(",")

        names = sorted(f["frames"])
        n_frames = round(T_END / OUT_DT) + 1
        assert names == [f"{k:06d}" for k in range(n_frames)]
        times = np.array([f["frames"][n].attrs["time"] for n in names])
        np.testing.assert_allclose(times, np.arange(n_frames) * OUT_DT, rtol=0, atol=1e-12)
        steps = np.array([f["frames"][n].attrs["step"] for n in names])
        assert steps[0] == 0 and np.all(np.diff(steps) > 0)
        n = None
        for name in names:
            g = f["frames"][name]
            assert set(FRAME_FIELDS) <= set(g)
            n = g["x"].shape[0] if n is None else n
            for field in FRAME_FIELDS:
                assert g[field].shape == (n,), (name, field)
                assert np.all(np.isfinite(g[field][()]))
            assert g["kind"].dtype.kind == "i"
            assert np.count_nonzero(g["kind"][()] == FLUID) == 200
            np.testing.assert_array_equal(g["position"][()], np.column_stack([g["x"][()], g["z"][()]]))
        assert n == prm["n_fluid"] + prm["n_wall"]

        # frame 0 is the start: at rest, in exact hydrostatic balance with the Tait EOS,
        # rho = rho0 (1 + 6 g (H - z)/c0^2)^(1/6), so p = rho0 g (H - z) to first order
        g0 = f["frames"]["000000"]
        fl = g0["kind"][()] == FLUID
        z0, p0, rho0 = g0["z"][()][fl], g0["p"][()][fl], g0["rho"][()][fl]
        assert np.all(g0["u"][()] == 0) and np.all(g0["w"][()] == 0)
        c0 = prm["c0"]
        np.testing.assert_allclose(rho0, 1000.0 * (1 + 6 * 9.81 * (0.5 - z0) / c0**2) ** (1 / 6), rtol=1e-13)
        np.testing.assert_allclose(p0, 1000.0 * 9.81 * (0.5 - z0), rtol=9.81 * 0.5 / c0**2, atol=1e-6)
        assert np.all(p0 >= 1000.0 * 9.81 * (0.5 - z0) - 1e-9)  # the exact profile is slightly above linear

        ser = {k: f["series"][k][()] for k in f["series"]}
        assert {"time", "E_pot", "E_kin", "step", "dt", "max_drho", "n_fluid", "n_total"} <= set(ser)
        lengths = {k: v.shape for k, v in ser.items()}
        assert len(set(lengths.values())) == 1, lengths
        t = ser["time"]
        assert t[0] == 0.0 and t[-1] == pytest.approx(T_END, abs=1e-12) and np.all(np.diff(t) > 0)
        assert len(t) >= round(T_END / 0.0025)  # one sample per series_interval at least
        # E_pot = g sum_i m_i z_i over the fluid, masses m = rho dx^2 of the initial state
        assert ser["E_pot"][0] == pytest.approx(9.81 * np.sum(rho0 * dx * dx * z0), rel=1e-12)
        assert np.all(ser["n_fluid"] == 200)


def test_result_reads_the_file_back(tank_run):
    out, result = tank_run
    again = weirsph.Result(out)  # a directory works as well as the file
    assert again.status == result.status == "complete"
    assert len(again) == round(T_END / OUT_DT) + 1
    last = again.frame(-1)
    assert last.time == pytest.approx(T_END, abs=1e-12)
    assert last.x.shape == last.p.shape == last.kind.shape
    np.testing.assert_array_equal(again.series["E_pot"], result.series["E_pot"])
    np.testing.assert_allclose(again.t_star, again.series["time"] * math.sqrt(9.81 / 0.5))
    assert again.parameters["n_fluid"] == 200


def test_xdmf_index_matches_the_datasets(tank_run):
    out, _ = tank_run
    root = ET.parse(out / "run.xdmf").getroot()
    assert root.tag == "Xdmf"
    collection = root.find("Domain/Grid")
    assert collection.get("GridType") == "Collection" and collection.get("CollectionType") == "Temporal"
    grids = collection.findall("Grid")
    with h5py.File(out / "run.h5", "r") as f:
        names = sorted(f["frames"])
        assert len(grids) == len(names)
        seen = 0
        for grid, name in zip(grids, names):
            frame = f["frames"][name]
            assert float(grid.find("Time").get("Value")) == pytest.approx(frame.attrs["time"], abs=1e-9)
            n = frame["x"].shape[0]
            assert int(grid.find("Topology").get("NumberOfElements")) == n
            assert grid.find("Geometry").get("GeometryType") == "XY"
            assert {a.get("Name") for a in grid.findall("Attribute")} >= {"u", "w", "rho", "p", "kind", "velocity"}
            velocity = next(a for a in grid.findall("Attribute") if a.get("Name") == "velocity")
            assert velocity.get("AttributeType") == "Vector"
            function = velocity.find("DataItem")
            assert function.get("ItemType") == "Function" and function.get("Dimensions") == f"{n} 3"
            assert [i.text.rsplit("/", 1)[1] for i in function.findall("DataItem")] == ["u", "w"]
            for item in grid.iter("DataItem"):
                if item.get("ItemType") == "Function":  # its arguments are checked as HDF items
                    continue
                assert item.get("Format") == "HDF"
                file_part, dataset = item.text.strip().split(":", 1)
                assert (out / file_part).resolve() == (out / "run.h5").resolve()
                assert dataset in f, dataset
                ds = f[dataset]
                assert tuple(int(v) for v in item.get("Dimensions").split()) == ds.shape
                assert int(item.get("Precision")) == ds.dtype.itemsize
                assert item.get("NumberType") == ("Float" if ds.dtype.kind == "f" else "Int")
                seen += 1
        assert seen == len(names) * 8  # geometry + u, w, rho, p, kind + velocity's u, w in every frame


# ---------------------------------------------------------------------------- interruption
def _frames_in_index(out: Path) -> int:
    try:
        return (out / "run.xdmf").read_text(encoding="utf-8").count('<Grid Name="frame')
    except FileNotFoundError:
        return 0


def _start_long_run(out: Path, at_least: int = 2):
    """`weirsph run hydrostatic_tank --set t_end=20` in a subprocess, returned once it has written
    ``at_least`` frames (counted in the atomically rewritten XDMF index, so they are on disk)."""
    proc = subprocess.Popen(
        weirsph_cmd() + ["run", "hydrostatic_tank", "--out", str(out), "--set", "t_end=20",
                         "--set", f"resolution={RES}", "--set", "output_interval=0.02", "--threads", "1",
                         "--no-progress"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV, preexec_fn=signals_as_from_a_terminal,
    )
    deadline = time.monotonic() + 60
    while _frames_in_index(out) < at_least:
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            stdout, stderr = proc.communicate()
            pytest.fail(f"run ended or stalled before {at_least} frames (rc {proc.returncode}): {stderr}")
        time.sleep(0.02)
    return proc, _frames_in_index(out)


def _check_readable(out: Path, n_seen: int, status: str):
    result = weirsph.Result(out)
    assert result.status == status
    assert len(result) >= n_seen
    np.testing.assert_allclose(result.frame_times, np.arange(len(result)) * 0.02, rtol=0, atol=1e-9)
    for k in range(len(result)):  # every frame, not only the last, reads back whole
        fr = result.frame(k)
        n = fr.x.shape[0]
        assert all(getattr(fr, fld).shape == (n,) for fld in FRAME_FIELDS)
        assert np.count_nonzero(fr.kind == FLUID) == 200
    lengths = {v.shape for v in result.series.values()}
    assert len(lengths) == 1, lengths
    assert result.series["time"][-1] >= result.frame_times[-1] - 1e-12
    return result


def test_sigterm_keeps_frames_and_exits_130(tmp_path):
    out = tmp_path / "term"
    proc, n_seen = _start_long_run(out, at_least=3)
    try:
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert_one_error_line(subprocess.CompletedProcess([], 130, stdout, stderr), "interrupted", str(out))
    assert stdout.strip().splitlines()[-1].startswith("weirsph: interrupted: ")
    result = _check_readable(out, n_seen, "interrupted")
    assert "interrupted" in result.summary
    # the XDMF index lists exactly the frames in the file
    assert _frames_in_index(out) == len(result)


def test_sigkill_leaves_a_readable_file(tmp_path):
    out = tmp_path / "kill"
    proc, n_seen = _start_long_run(out, at_least=3)
    try:
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    _check_readable(out, n_seen, "running")  # killed: no chance to record a status


# ---------------------------------------------------------------------------- refusals
def _digest(path: Path) -> tuple[str, int]:
    return hashlib.sha256(path.read_bytes()).hexdigest(), path.stat().st_mtime_ns


def test_bad_scene_leaves_an_existing_run_untouched(tank_run, tmp_path):
    src, _ = tank_run
    out = tmp_path / "existing"
    shutil.copytree(src, out)
    before = {name: _digest(out / name) for name in ("run.h5", "run.xdmf")}
    overlapping = tmp_path / "overlap.toml"
    text = weirsph.builtin_scenes()["hydrostatic_tank"].read_text(encoding="utf-8")
    overlapping.write_text(text.replace("z = [0.0, 0.5]              # [m]", "z = [-0.1, 0.5]"), encoding="utf-8")
    assert overlapping.read_text(encoding="utf-8") != text
    cases = [
        (["hydrostatic_tank", "--set", "resolution=abc"], ["key 'resolution' = 'abc'", "wrong type"]),
        (["hydrostatic_tank", "--set", "resolution=2"], ["thickness 0.2 m"]),
        (["hydrostatic_tank", "--set", "colour=blue"], ["unknown key 'colour'"]),
        ([overlapping], ["overlaps wall[0] ('bed')"]),
        (["no_such_scene"], ["no built-in scene"]),
    ]
    for args, fragments in cases:
        proc = cli("run", *args, "--out", out)
        assert proc.returncode == 2, (args, proc.stderr)
        assert_one_error_line(proc, *fragments)
        assert proc.stdout == ""  # refused before the run started: no summary line
        assert {name: _digest(out / name) for name in before} == before, args
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in src.iterdir())
    assert weirsph.Result(out).status == "complete"


def test_plot_refuses_files_that_are_not_runs(tmp_path):
    text = tmp_path / "text" / "run.h5"
    text.parent.mkdir()
    text.write_text("this is not HDF5\n", encoding="utf-8")
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f.create_dataset("data", data=np.arange(5))
        f.attrs["format"] = "something-else"
    cases = [
        (text, "not a readable HDF5 file"),
        (foreign, "not a weirsph run"),
        (tmp_path / "missing" / "run.h5", "no such file"),
    ]
    for path, fragment in cases:
        proc = cli("plot", path)
        assert proc.returncode == 2, proc.stderr
        assert_one_error_line(proc, str(path), fragment)
        with pytest.raises(RunFileError, match=fragment):
            weirsph.Result(path)
    assert not list(tmp_path.rglob("*.png"))


def test_a_frame_cut_short_is_skipped_on_reading(tank_run, tmp_path):
    # a hard kill in the middle of a frame can leave a group without its time or fields
    src, _ = tank_run
    path = tmp_path / "run.h5"
    shutil.copy(src / "run.h5", path)
    n = len(weirsph.Result(path))
    with h5py.File(path, "a") as f:
        g = f["frames"].create_group(f"{n:06d}")
        g.create_dataset("x", data=np.zeros(3))
    result = weirsph.Result(path)
    assert len(result) == n
    assert result.frame(-1).time == pytest.approx(T_END, abs=1e-12)


def test_sigterm_during_a_frame_write_waits_for_the_write(tmp_path, monkeypatch):
    # a signal that lands while a frame is being written must not leave a half-written frame
    from weirsph.io import output

    original = output.RunWriter.write_frame
    calls = []

    def write_frame(self, t, step, store):
        calls.append(t)
        if len(calls) == 3:
            os.kill(os.getpid(), signal.SIGTERM)  # arrives in the middle of this write
            time.sleep(0.01)
        original(self, t, step, store)

    monkeypatch.setattr(output.RunWriter, "write_frame", write_frame)
    scene = weirsph.load_scene("hydrostatic_tank", resolution=RES, t_end=1.0, output_interval=OUT_DT)
    before = weirsph.set_threads(None)
    sigterm_before = signal.getsignal(signal.SIGTERM)
    try:
        with pytest.raises(weirsph.RunInterrupted):
            weirsph.run(scene, tmp_path / "w", threads=1, progress=False, quiet=True)
    finally:
        weirsph.set_threads(before)
    assert len(calls) == 3
    result = weirsph.Result(tmp_path / "w")
    assert result.status == "interrupted"
    assert len(result) == 3  # the third frame was completed, then the run stopped
    with h5py.File(tmp_path / "w" / "run.h5", "r") as f:
        assert all(set(FRAME_FIELDS) <= set(f["frames"][n]) for n in f["frames"])
    assert signal.getsignal(signal.SIGTERM) is sigterm_before  # the handler was restored


def test_appending_no_rows_to_profile_series(tmp_path):
    """A checkpoint due just after a frame flushes the series with no row sampled since:
    nothing is appended, to the envelope and profile series (samples x bins) too, and the
    rows that follow land where they belong."""
    from weirsph.compile import compile_scene
    from weirsph.io.output import RunWriter

    compiled = compile_scene(weirsph.load_scene("hydrostatic_tank", resolution=10))
    writer = RunWriter(tmp_path, compiled, ["time", "profile"], {"profile": 3})
    writer.append_series({"time": [], "profile": []})
    writer.append_series({"time": [0.1, 0.2], "profile": [[1, 2, 3], [4, 5, 6]]})
    writer.append_series({"time": [], "profile": []})
    ser = writer.file["series"]
    assert ser["time"].shape == (2,) and ser["profile"].shape == (2, 3) and writer.n_series == 2
    assert ser["profile"][1].tolist() == [4.0, 5.0, 6.0]
    writer.file.close()
