"""The XDMF index run.xdmf: read back by VTK's XDMF reader (the one ParaView uses) with every
frame, its particle count and its fields, the velocity as a vector; added to in place, at a
cost per frame that does not grow with the number of frames; rewritten whole, from the frames
of run.h5, by a resumed run, which also repairs an index torn by a crash."""

from __future__ import annotations

import importlib.util
import os
import shutil
import signal
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest

import weirsph
from helpers import ENV, KILL_AT_A_FRAME, run_cli
from weirsph.compile import compile_scene
from weirsph.io import output
from weirsph.io.output import RunWriter

#: an open channel (inflow and outflow buffers: the particle count changes between frames)
SCENE, VALUES = "open_channel", {"resolution": 10, "t_end": 0.3, "output_interval": 0.025}
N_FRAMES = 13
TAIL = b"</Grid>\n</Domain>\n</Xdmf>\n"
HAVE_VTK = (importlib.util.find_spec("vtkmodules") is not None
            and importlib.util.find_spec("vtkmodules.vtkIOXdmf2") is not None)


@pytest.fixture(scope="module")
def channel_run(tmp_path_factory):
    """A short open-channel run (about 600 steps, 13 frames) with its end checkpoint."""
    out = tmp_path_factory.mktemp("channel") / "run"
    before = weirsph.set_threads(None)
    try:
        weirsph.run(weirsph.load_scene(SCENE, **VALUES), out, threads=1, progress=False, quiet=True,
                    checkpoint_every=1e6)
    finally:
        weirsph.set_threads(before)
    return out


def h5_frames(out: Path) -> list[dict]:
    """Every frame of run.h5: name, time and fields."""
    with h5py.File(out / "run.h5", "r") as f:
        return [{"name": name, "time": float(g.attrs["time"]), **{k: g[k][()] for k in g}}
                for name, g in ((name, f["frames"][name]) for name in sorted(f["frames"]))]


def read_with_vtk(path: Path, times=None) -> tuple[list[float], dict]:
    """The index as ParaView reads it: vtkXdmfReader's TIME_STEPS, and for each time in
    ``times`` (default: all) the points and the point arrays (numpy) of that step."""
    xdmf2 = pytest.importorskip("vtkmodules.vtkIOXdmf2")
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline as SDDP

    reader = xdmf2.vtkXdmfReader()
    reader.SetFileName(str(path))
    reader.UpdateInformation()
    info = reader.GetOutputInformation(0)
    steps = list(info.Get(SDDP.TIME_STEPS())) if info.Has(SDDP.TIME_STEPS()) else []
    data = {}
    for t in steps if times is None else times:
        reader.UpdateTimeStep(t)
        grid = reader.GetOutputDataObject(0)
        pd = grid.GetPointData()
        arrays = {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)) for i in range(pd.GetNumberOfArrays())}
        components = {pd.GetArrayName(i): pd.GetArray(i).GetNumberOfComponents() for i in range(pd.GetNumberOfArrays())}
        vectors = pd.GetVectors()
        data[t] = {
            "n": grid.GetNumberOfPoints(),
            "points": vtk_to_numpy(grid.GetPoints().GetData()) if grid.GetNumberOfPoints() else np.zeros((0, 3)),
            "arrays": arrays,
            "components": components,
            "vectors": vectors.GetName() if vectors is not None else None,
        }
    return steps, data


def index_frames(out: Path) -> list[tuple[str, float]]:
    """(name, time) of every grid the index lists; parsing fails on a torn document."""
    root = ET.parse(out / "run.xdmf").getroot()
    return [(g.get("Name").removeprefix("frame"), float(g.find("Time").get("Value")))
            for g in root.find("Domain/Grid").findall("Grid")]


def assert_index_lists_the_run(out: Path) -> None:
    """The index names exactly the frames of run.h5 and VTK finds all of them."""
    frames = h5_frames(out)
    listed = index_frames(out)
    assert [name for name, _ in listed] == [fr["name"] for fr in frames]
    np.testing.assert_allclose([t for _, t in listed], [fr["time"] for fr in frames], rtol=1e-9, atol=1e-12)
    if HAVE_VTK:  # (where vtk is absent, the test of the index's XML still runs)
        steps, _ = read_with_vtk(out / "run.xdmf", times=[])
        np.testing.assert_allclose(steps, [fr["time"] for fr in frames], rtol=1e-9, atol=1e-12)


# ---------------------------------------------------------------------------- read by VTK
def test_vtk_reads_every_frame_with_its_particles_and_fields(channel_run):
    frames = h5_frames(channel_run)
    assert len(frames) == N_FRAMES
    counts = [fr["x"].shape[0] for fr in frames]
    assert len(set(counts)) > 1, counts  # the open boundaries change the particle count

    steps, data = read_with_vtk(channel_run / "run.xdmf")
    np.testing.assert_allclose(steps, [fr["time"] for fr in frames], rtol=1e-9, atol=1e-12)
    assert len(data) == len(frames)
    for t, fr in zip(steps, frames):
        got, n = data[t], fr["x"].shape[0]
        assert got["n"] == n, (fr["name"], got["n"], n)
        np.testing.assert_array_equal(got["points"], np.column_stack([fr["x"], fr["z"], np.zeros(n)]))
        assert {"u", "w", "rho", "p", "kind", "velocity"} <= set(got["arrays"])
        for name in ("u", "w", "rho", "p", "kind"):
            assert got["components"][name] == 1, name
            np.testing.assert_array_equal(got["arrays"][name], fr[name], err_msg=f"{fr['name']} {name}")
        assert got["components"]["velocity"] == 3
        assert got["vectors"] == "velocity"  # the active vectors: what Glyph and StreamTracer take
        np.testing.assert_array_equal(got["arrays"]["velocity"], np.column_stack([fr["u"], fr["w"], np.zeros(n)]))


# ---------------------------------------------------------------------------- cost per frame
def _wchar() -> int:
    """Bytes this process has handed to write system calls (/proc/self/io)."""
    with open("/proc/self/io", encoding="utf-8") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("wchar:"))


def test_the_index_grows_in_place_by_one_grid_per_frame(tmp_path):
    if not Path("/proc/self/io").is_file():
        pytest.skip("needs /proc/self/io")
    compiled = compile_scene(weirsph.load_scene("hydrostatic_tank", resolution=10))
    store = compiled.store
    writer = RunWriter(tmp_path, compiled, ["time"])
    path = writer.xdmf_path
    sizes, written = [], []
    try:
        for k in range(220):
            before = path.read_bytes() if k else b""
            if k == 2:  # a mark in the head (same length): survives only if the head is never rewritten
                marked = before.replace(b"Xdmf.dtd", b"XDMF.DTD")
                path.write_bytes(marked)
                before, inode = marked, path.stat().st_ino
            w0 = _wchar()
            writer.write_frame(100.5 + k, k, store)  # times of one printed length: "100.5" ... "319.5"
            written.append(_wchar() - w0)
            after = path.read_bytes()
            sizes.append(len(after))
            assert after.endswith(TAIL)
            if k:  # everything before the old tail is as it was
                assert after[: len(before) - len(TAIL)] == before[: -len(TAIL)], k
            if k >= 2:
                assert path.stat().st_ino == inode, k  # written in place, not replaced
            if k in (0, 1, 50, 219):
                assert len(index_frames(tmp_path)) == k + 1  # a whole document after every frame
    finally:
        writer.file.close()
    growth = np.diff(sizes)
    assert np.all(growth == growth[0]), set(growth.tolist())  # the same grid, one more each frame
    assert b"XDMF.DTD" in after
    # bytes written per frame (run.h5 and the index together) do not grow with the frame
    # count: a whole rewrite would add the index's growth (200 grids, about 300 kB) to the last
    early, late = np.median(written[10:20]), np.median(written[210:220])
    assert late - early < 0.1 * (sizes[215] - sizes[15]), (early, late)


def test_a_damaged_index_is_rewritten_whole_at_the_next_frame(tmp_path, monkeypatch):
    compiled = compile_scene(weirsph.load_scene("hydrostatic_tank", resolution=10))
    store = compiled.store
    writer = RunWriter(tmp_path, compiled, ["time"])
    try:
        for k in range(3):
            writer.write_frame(0.01 * k, k, store)
        text = writer.xdmf_path.read_bytes()
        writer.xdmf_path.write_bytes(text[: len(text) - 40])  # cut short, as by a crash in a write
        writer.write_frame(0.03, 3, store)
        assert [name for name, _ in index_frames(tmp_path)] == [f"{k:06d}" for k in range(4)]

        writer.xdmf_path.unlink()
        writer.write_frame(0.04, 4, store)
        assert len(index_frames(tmp_path)) == 5

        pwrite = os.pwrite

        def half_write(fd, data, offset):  # a write cut short (disk full): part of the grid lands
            return pwrite(fd, data[: len(data) // 2], offset)

        monkeypatch.setattr(output.os, "pwrite", half_write)
        with pytest.raises(OSError, match="short write"):
            writer.write_frame(0.05, 5, store)
        monkeypatch.undo()
        with pytest.raises(ET.ParseError):
            index_frames(tmp_path)  # torn
        writer.write_frame(0.06, 6, store)
        assert [name for name, _ in index_frames(tmp_path)] == [f"{k:06d}" for k in range(7)]
    finally:
        writer.file.close()


def test_a_new_run_rewrites_a_torn_index_left_in_its_directory(tmp_path):
    (tmp_path / "run.xdmf").write_bytes(b'<?xml version="1.0" ?>\n<Xdmf><Domain><Grid Name="frame0000')
    compiled = compile_scene(weirsph.load_scene("hydrostatic_tank", resolution=10))
    writer = RunWriter(tmp_path, compiled, ["time"])
    try:
        writer.write_frame(0.0, 0, compiled.store)
        writer.write_frame(0.01, 1, compiled.store)
    finally:
        writer.file.close()
    assert index_frames(tmp_path) == [("000000", 0.0), ("000001", 0.01)]
    assert (tmp_path / "run.xdmf").read_bytes().endswith(TAIL)


# ---------------------------------------------------------------------------- resumed runs
def test_a_resumed_run_lists_exactly_the_frames_of_its_file(channel_run, tmp_path):
    """Killed after frame 5 with a checkpoint before frame 3: resume cuts run.h5 back, rewrites
    the index from the frames kept and adds the rest; the index is byte for byte that of the
    uninterrupted run."""
    out = tmp_path / "killed"
    script = KILL_AT_A_FRAME.format(step=100, frame=5, scene=SCENE, values=VALUES)
    proc = subprocess.run([sys.executable, "-c", script, str(out)], capture_output=True, text=True, env=ENV,
                          timeout=300)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert len(index_frames(out)) == 6
    from weirsph.io import checkpoint

    assert 0 < checkpoint.load(out).loop["n_frames"] < 6

    proc = run_cli("resume", out, "--threads", "1", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert len(index_frames(out)) == N_FRAMES
    assert_index_lists_the_run(out)
    assert (out / "run.xdmf").read_bytes() == (channel_run / "run.xdmf").read_bytes()
    assert not (out / "run.xdmf.tmp").exists()


def _cut_inside_a_grid(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 700])


def _zeros_after_the_grids(path: Path) -> None:
    # a machine crash after the file grew but before its new bytes reached the disk
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - len(TAIL)] + b"\0" * 1500)


def _garbage(path: Path) -> None:
    path.write_bytes(b"\x89not xml at all")


@pytest.mark.parametrize("damage", [_cut_inside_a_grid, _zeros_after_the_grids, _garbage, Path.unlink])
def test_resume_repairs_a_torn_index(channel_run, tmp_path, damage):
    out = tmp_path / "torn"
    shutil.copytree(channel_run, out)
    damage(out / "run.xdmf")
    if (out / "run.xdmf").exists():
        with pytest.raises(ET.ParseError):
            index_frames(out)
    proc = run_cli("resume", out, "--t-end", "0.35", "--threads", "1", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert len(index_frames(out)) == N_FRAMES + 2
    assert_index_lists_the_run(out)
