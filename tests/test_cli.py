"""The `weirsph` command line (scenes, run, plot, error handling), the figures and the Python API."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

import weirsph
from helpers import ENV, FOUNTAIN, PNG_MAGIC, run_cli
from weirsph import cli, plots

SUMMARY = re.compile(
    r"^weirsph: (?P<status>\w+): (?P<n>\d+) particles \((?P<fluid>\d+) fluid\), (?P<steps>\d+) steps, "
    r"(?P<wall>[\d.]+) s wall, [\d.e+-]+ particle-steps/s; time loop (?P<loop>[\d.]+) s apart from output, "
    r"[\d.e+-]+ particle-steps/s$"
)






@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """The tank at H/dx = 10 to t = 0.03 s, with and without the correction, run through the CLI."""
    root = tmp_path_factory.mktemp("cli")
    procs = {}
    for tag, corr in (("on", "true"), ("off", "false")):
        procs[tag] = run_cli("run", "hydrostatic_tank", "--out", root / tag, "--set", "resolution=10",
                             "--set", "t_end=0.03", "--set", "output_interval=0.01",
                             "--set", f"hydrostatic_correction={corr}", "--threads", "1", "--no-progress")
    return root, procs


def test_the_summary_line_and_the_profile_say_where_the_time_went(tmp_path):
    """The summary line gives the time loop apart from output (at most the wall time); with
    --profile the parts of the loop follow it, each effect of the scene named, their seconds
    summing to the loop's wall time (to the printed millisecond) and the shares to 100 %."""
    proc = run_cli("run", "draining_tank", "--out", tmp_path / "p", "--set", "t_end=0.05", "--threads", "1",
                   "--no-progress", "--profile")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    m = next(SUMMARY.match(line) for line in lines if SUMMARY.match(line))
    assert 0 < float(m["loop"]) <= float(m["wall"])
    head = next(k for k, line in enumerate(lines) if line.startswith("weirsph: profile of the time loop"))
    total = float(re.search(r"\(([\d.]+) s wall\)", lines[head]).group(1))
    parts = [re.match(r"^  (\S.*?)\s+([\d.]+) s\s+([\d.]+) %$", line) for line in lines[head + 1:]
             if line.startswith("  ") and not line.startswith("    ")]
    assert [p.group(1).split(" (")[0] for p in parts] == ["core steps", "effects", "series samples and checks",
                                                         "output", "other"]
    assert sum(float(p.group(2)) for p in parts) == pytest.approx(total, abs=0.003)
    assert sum(float(p.group(3)) for p in parts) == pytest.approx(100.0, abs=0.3)
    effects = {line.split()[0] for line in lines[head + 1:] if line.startswith("    ")}
    assert "sinks" in effects and "wall_pressure" in effects


def assert_png(path: Path):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, path
    assert len(data) > 10_000, path
    img = imread(path)
    assert img.shape[0] > 300 and img.shape[1] > 300
    assert img[..., :3].std() > 0.05  # a drawing, not a blank canvas


# ---------------------------------------------------------------------------- scenes
def test_scenes_lists_every_builtin():
    proc = run_cli("scenes")
    assert proc.returncode == 0 and proc.stderr == ""
    lines = proc.stdout.strip().splitlines()
    builtins = weirsph.builtin_scenes()
    assert len(lines) == len(builtins) >= 3
    for line in lines:
        name, description = line.split(": ", 1)
        assert name in builtins
        assert description == tomllib.loads(builtins[name].read_text(encoding="utf-8"))["description"]
    assert sorted(line.split(":")[0] for line in lines) == sorted(builtins)


# ---------------------------------------------------------------------------- run
def test_run_with_set_writes_files_and_summary(two_runs):
    root, procs = two_runs
    for tag, proc in procs.items():
        assert proc.returncode == 0, proc.stderr
        assert proc.stderr == ""  # --no-progress: nothing on stderr
        last = proc.stdout.strip().splitlines()[-1]
        m = SUMMARY.match(last)
        assert m, last
        assert m["status"] == "complete" and int(m["fluid"]) == 200 and int(m["steps"]) > 0
        assert (root / tag / "run.h5").stat().st_size > 0 and (root / tag / "run.xdmf").stat().st_size > 0
        res = weirsph.Result(root / tag)
        assert res.status == "complete"
        assert res.parameters["resolution"] == 10 and res.parameters["t_end"] == 0.03  # the --set values
        assert bool(res.parameters["hydrostatic_correction"]) is (tag == "on")
        assert ("hydrostatic_correction" in res.parameters["effects"]) is (tag == "on")
        assert len(res) == 4 and int(m["steps"]) == int(res.series["step"][-1])
        assert int(m["n"]) == res.parameters["n_fluid"] + res.parameters["n_wall"]


def test_run_progress_bar_only_when_asked(tmp_path):
    proc = run_cli("run", "hydrostatic_tank", "--out", tmp_path / "p", "--set", "resolution=10",
                   "--set", "t_end=0.01", "--threads", "1", "--progress")
    assert proc.returncode == 0, proc.stderr
    assert "hydrostatic_tank [" in proc.stderr and "100.0%" in proc.stderr
    assert SUMMARY.match(proc.stdout.strip().splitlines()[-1])
    # t_end shorter than the scene's output_interval (0.5 s): frames at 0 and t_end
    assert len(weirsph.Result(tmp_path / "p")) == 2


def test_unstable_run_exits_3(tmp_path):
    scene = tmp_path / "fountain.toml"
    scene.write_text(FOUNTAIN, encoding="utf-8")
    proc = run_cli("run", scene, "--out", tmp_path / "f", "--threads", "1", "--no-progress")
    assert proc.returncode == 3, proc.stdout + proc.stderr
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("weirsph: error: unstable at t = ") and "Traceback" not in proc.stderr
    assert "left the domain" in err[0] and "particle" in err[0]
    assert SUMMARY.match(proc.stdout.strip().splitlines()[-1])["status"] == "unstable"
    res = weirsph.Result(tmp_path / "f")
    assert res.status == "unstable" and len(res) >= 1


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["run", "no_such_scene", "--out", "{d}"], "no built-in scene"),
        (["run", "hydrostatic_tank", "--out", "{d}", "--set", "resolution"], "expected KEY=VALUE"),
        (["run", "hydrostatic_tank", "--out", "{d}", "--set", "colour=blue"], "unknown key 'colour'"),
        (["run", "hydrostatic_tank", "--out", "{d}", "--set", "hydrostatic_correction=yes"], "wrong type"),
        (["run", "hydrostatic_tank", "--out", "{d}", "--set", "courant=3"], "key 'courant' = 3"),
        (["run", "hydrostatic_tank", "--out", "{d}", "--threads", "0"], "--threads"),
        (["run", "hydrostatic_tank"], "--out"),
        (["frobnicate"], "invalid choice"),
        (["plot"], "RUN"),
        # numbers inside arrays, cross-key checks and the output cadence (issue 13)
        (["run", "hydrostatic_tank", "--out", "{d}", "--set", "gravity=[0,inf]"],
         "key 'gravity' = [0, inf]: every entry must be finite"),
        (["run", "hydrostatic_tank", "--out", "{d}", "--set", "domain.x=[-0.2,inf]"],
         "key 'domain.x' = [-0.2, inf]: every entry must be finite"),
        (["run", "hydrostatic_tank", "--out", "{d}", "--set", "fluid[0].velocity=[nan,0]"],
         "key 'fluid[0].velocity' = [nan, 0]"),
        (["run", "hydrostatic_tank", "--out", "{d}", "--set", "gravity=[0,0]"], "'gravity' = [0, 0] and 'c0' = \"auto\""),
        (["run", "open_channel", "--out", "{d}", "--set", "outflow.x=-0.2", "--set", "fluid[0].x=[0,0.1]"],
         "'inflow.x' = 0.0 and 'outflow.x' = -0.2"),
        (["run", "hydrostatic_tank", "--out", "{d}", "--set", "t_end=0.05", "--set", "output_interval=1e-6"],
         "key 'output_interval' = 1e-06: t_end = 0.05 s asks for 50,000 frames"),
        (["plot", "{d}", "--time", "nan"], "argument --time/-t: expected a time in seconds (a finite number), got 'nan'"),
        (["plot", "{d}", "--time", "inf"], "got 'inf'"),
        (["plot", "{d}", "--time=-inf"], "got '-inf'"),
    ],
)
def test_bad_input_gives_one_error_line_and_exit_2(argv, fragment, tmp_path, capsys):
    d = tmp_path / "never"
    code = cli.main([a.format(d=d) for a in argv])
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("weirsph: error: "), captured.err
    assert fragment in lines[0]
    assert captured.out == ""
    assert not d.exists()  # nothing written for bad input


@pytest.mark.parametrize("content, fragment", [
    (lambda text: text.replace("still water", "eau calme, réservoir").encode("latin-1"), "not UTF-8 text"),
    (lambda text: bytes(range(256)) * 4, "not UTF-8 text"),
])
def test_scene_file_not_utf8_gives_exit_2(content, fragment, tmp_path, capsys):
    """A scene file in latin-1 or binary garbage: one line naming the file (issue 13; once a raw
    UnicodeDecodeError without the file's name, exit 1)."""
    path = tmp_path / "scene.toml"
    path.write_bytes(content(weirsph.builtin_scenes()["hydrostatic_tank"].read_text(encoding="utf-8")))
    d = tmp_path / "never"
    code = cli.main(["run", str(path), "--out", str(d)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith(f"weirsph: error: scene file {path}: {fragment}")
    assert not d.exists()
    # the same file as the scene of a sweep
    code = cli.main(["sweep", str(path), "--axis", "resolution=10,12", "--out", str(d), "--serial"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith(f"weirsph: error: scene file {path}: {fragment}"), err
    assert not d.exists()


def test_run_of_a_stored_scene_that_is_not_toml_gives_exit_2(two_runs, tmp_path, capsys):
    """`weirsph plot` of a run whose stored scene is not TOML: a one-line error naming the run
    file and the problem, exit 2."""
    import shutil

    import h5py

    root, _ = two_runs
    path = tmp_path / "run.h5"
    shutil.copy(root / "on" / "run.h5", path)
    with h5py.File(path, "a") as f:
        f["scene"].attrs["resolved_toml"] = 'depth = = 0.5'
    code = cli.main(["plot", str(path), "--out", str(tmp_path / "figs")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith(f"weirsph: error: {path}: the run's stored scene") and "not valid TOML" in err[0]
    assert "line 1" in err[0]


def test_console_script_exit_status(tmp_path):
    proc = run_cli("run", "hydrostatic_tank", "--out", tmp_path / "x", "--set", "depth=-1")
    assert proc.returncode == 2
    assert proc.stderr.strip() == "weirsph: error: key 'depth' = -1: must be > 0"
    assert run_cli("--help").returncode == 0 and run_cli().returncode == 2


# ---------------------------------------------------------------------------- plot
def test_plot_writes_the_standard_figures(two_runs, tmp_path):
    root, _ = two_runs
    runs = [root / "on" / "run.h5", root / "off" / "run.h5"]
    proc = run_cli("plot", *runs)
    assert proc.returncode == 0, proc.stderr
    written = [Path(line) for line in proc.stdout.strip().splitlines()]
    expected = {root / "on" / "pressure_snapshot.png", root / "off" / "pressure_snapshot.png",
                root / "on" / "energy_drift.png"}  # drift of both runs, next to the first
    assert set(written) == expected
    for path in written:
        assert_png(path)

    out = tmp_path / "figs"
    proc = run_cli("plot", root / "on", root / "off", "--out", out, "--time", "0")
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["on_pressure_snapshot.png", "on_pressure_snapshot_t0s.png", "off_pressure_snapshot.png",
                            "off_pressure_snapshot_t0s.png", "energy_drift.png"])
    for name in names:
        assert_png(out / name)
    # the snapshot at t = 0 differs from the last frame's
    assert (out / "on_pressure_snapshot.png").read_bytes() != (out / "on_pressure_snapshot_t0s.png").read_bytes()


def test_plot_functions_return_their_paths(two_runs, tmp_path):
    root, _ = two_runs
    on, off = weirsph.Result(root / "on"), weirsph.Result(root / "off")
    assert plots.run_label(on) == "H/dx = 10, correction on"
    assert plots.run_label(off) == "H/dx = 10, correction off"
    paths = plots.pressure_snapshot(on, out_dir=tmp_path, time=0.011)
    assert [p.name for p in paths] == ["pressure_snapshot.png", "pressure_snapshot_t0.01s.png"]
    drift = plots.energy_drift([on, off], out_dir=tmp_path)
    assert drift == [tmp_path / "energy_drift.png"]
    single = plots.energy_drift(on, out_dir=tmp_path, filename="one.png")
    for path in paths + drift + single:
        assert path.is_file()
        assert_png(path)


# ---------------------------------------------------------------------------- Python API
def test_python_api_driver_script(tmp_path):
    script = tmp_path / "drive.py"
    script.write_text(textwrap.dedent(f"""
        import math
        import weirsph

        scene = weirsph.load_scene("hydrostatic_tank", resolution=10, t_end=0.02, output_interval=0.01)
        result = weirsph.run(scene, out={str(tmp_path / "api")!r}, threads=1)
        e = result.series["E_pot"]
        drift = result.energy_drift()
        print("RESULT", len(e), e[0], 100 * drift[-1], len(result), result.status)
    """), encoding="utf-8")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=ENV, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    # weirsph.run prints the same lines as the CLI: the problem's size, then the summary
    assert lines[0].startswith("weirsph: hydrostatic_tank: about ") and SUMMARY.match(lines[1])
    tag, n, e0, drift_pc, frames, status = lines[-1].split()
    assert tag == "RESULT" and status == "complete" and int(frames) == 3
    assert int(n) >= 3
    # E_pot(0) = g rho L H^2 / 2 for a still 1 m x 0.5 m tank, within the < 1 % compression
    assert float(e0) == pytest.approx(9.81 * 1000 * 1.0 * 0.5**2 / 2, rel=0.01)
    assert math.isfinite(float(drift_pc)) and abs(float(drift_pc)) < 0.1
    res = weirsph.Result(tmp_path / "api")
    np.testing.assert_allclose(res.series["E_pot"][0], float(e0), rtol=1e-12)
