"""Nothing lost, nothing crashes: a run directory claimed by one run at a time, a finished
run kept unless overwritten, a full disk that ends the run with its cause and a readable
file, a problem too large for the machine refused before it is allocated, a second Ctrl-C
that cannot cut the closing short (weirsph.io.rundir, weirsph.io.system,
weirsph.solver.orchestration)."""

from __future__ import annotations

import errno
import os
import resource
import shutil
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import h5py
import pytest

import weirsph
from helpers import ENV, run_cli, signals_as_from_a_terminal, start_cli, weirsph_cmd
from weirsph import cli
from weirsph.compile import compile_scene, estimate_problem
from weirsph.io import checkpoint, system
from weirsph.io.output import RunWriter, WriteFailed
from weirsph.io.rundir import LOCK, RESERVE, RunDirectory, RunDirectoryError
from weirsph.solver import orchestration

TANK = ("hydrostatic_tank", "--set", "resolution=10", "--threads", "1", "--no-progress")


def status_of(directory: Path) -> str:
    with h5py.File(directory / "run.h5", "r", locking=False) as f:
        return str(f.attrs["status"])


def frames_of(directory: Path) -> int:
    with h5py.File(directory / "run.h5", "r", locking=False) as f:
        return len(f["frames"])


def wait_for_frames(directory: Path, k: int, proc) -> None:
    """Wait until the run ``proc`` writing ``directory`` has written ``k`` frames (it fails if
    the run ends first; the run's own end bounds the wait, no clock)."""
    while True:
        assert proc.poll() is None, proc.communicate()
        try:
            if (directory / "run.xdmf").is_file() and frames_of(directory) >= k:
                return
        except (OSError, KeyError):
            pass
        time.sleep(0.02)


#: ``python -c HOLD_AT_A_FRAME K ARGS...``: ``weirsph ARGS``, stopping itself (SIGSTOP) right
#: after frame K is written; SIGCONT lets it go on
HOLD_AT_A_FRAME = textwrap.dedent("""
    import os, signal, sys
    from weirsph import cli
    from weirsph.io import output

    k = int(sys.argv[1])
    write = output.RunWriter.write_frame

    def write_frame(self, t, step, store):
        write(self, t, step, store)
        if len(self.frames) == k + 1:
            os.kill(os.getpid(), signal.SIGSTOP)

    output.RunWriter.write_frame = write_frame
    sys.exit(cli.main(sys.argv[2:]))
""")


def start_held(frame: int, *args) -> subprocess.Popen:
    """Start ``weirsph ARGS`` and return once it has written frame ``frame`` and stopped
    itself: held there whatever the machine's speed, until SIGCONT."""
    proc = subprocess.Popen([sys.executable, "-c", HOLD_AT_A_FRAME, str(frame), *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
                            preexec_fn=signals_as_from_a_terminal)
    _, status = os.waitpid(proc.pid, os.WUNTRACED)
    if not os.WIFSTOPPED(status):  # it ended first (and is reaped): say how
        proc.returncode = os.waitstatus_to_exitcode(status)
        out, err = proc.communicate()
        raise AssertionError(f"the run ended (rc {proc.returncode}) before frame {frame}: {err}")
    return proc


# ---------------------------------------------------------------------------- one run at a time
def test_a_second_run_into_a_running_runs_directory_is_refused_and_loses_nothing(tmp_path):
    """The second run is refused naming the first's pid, and does not touch its files: the
    first run completes with every frame (before, the second truncated run.h5 to zero bytes
    when HDF5 opened it for writing, and the first lost every frame)."""
    out = tmp_path / "D"
    # the first run is held (after its second frame) while the second tries: it would otherwise
    # finish first now and then, and the second would meet a finished run instead
    first = start_held(1, "run", *TANK, "--set", "t_end=0.6", "--set", "output_interval=0.05", "--out", out)
    try:
        assert frames_of(out) == 2
        try:
            size = (out / "run.h5").stat().st_size
            second = run_cli("run", *TANK, "--set", "t_end=0.05", "--out", out)
            assert second.returncode == 2, second.stderr
            assert f"a run is in progress in {out} (pid {first.pid})" in second.stderr
            assert second.stderr.count("\n") == 1 and "Traceback" not in second.stderr
            assert (out / "run.h5").stat().st_size >= size
            again = run_cli("resume", out)  # a resume is refused too (here for want of a checkpoint, first)
            assert again.returncode == 2
        finally:
            os.kill(first.pid, signal.SIGCONT)
    finally:
        stdout, stderr = first.communicate(timeout=300)
    assert first.returncode == 0, stderr
    assert status_of(out) == "complete" and frames_of(out) == 13
    assert not (out / LOCK).exists() and not (out / RESERVE).exists()


def test_a_stale_lock_is_taken_over(tmp_path):
    """A lock whose process is gone (a run killed with SIGKILL) does not block the directory."""
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    tmp_path.joinpath(LOCK).write_text(f"pid={pid}\nhost={os.uname().nodename}\n", encoding="utf-8")
    claim = RunDirectory.claim(tmp_path)
    assert f"pid={os.getpid()}" in (tmp_path / LOCK).read_text(encoding="utf-8")
    claim.release()
    assert not (tmp_path / LOCK).exists()


def test_a_live_lock_of_this_process_is_refused(tmp_path):
    with RunDirectory.claim(tmp_path):
        with pytest.raises(RunDirectoryError, match=rf"a run is in progress in {tmp_path} \(pid {os.getpid()}\)"):
            RunDirectory.claim(tmp_path)
    RunDirectory.claim(tmp_path).release()  # released: free again


def test_concurrent_claims_one_wins(tmp_path):
    """Of many threads claiming one directory at once, exactly one gets it."""
    won, refused = [], []
    barrier = threading.Barrier(8)

    def claim():
        barrier.wait()
        try:
            won.append(RunDirectory.claim(tmp_path, reserve_bytes=0))
        except RunDirectoryError:
            refused.append(1)

    threads = [threading.Thread(target=claim) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(won) == 1 and len(refused) == 7
    won[0].release()


# ---------------------------------------------------------------------------- a finished run is kept
def test_a_finished_run_is_kept_unless_overwrite(tmp_path):
    out = tmp_path / "D"
    assert run_cli("run", *TANK, "--set", "t_end=0.02", "--out", out, "--checkpoint-every", "100").returncode == 0
    before = (out / "run.h5").read_bytes()
    proc = run_cli("run", *TANK, "--set", "t_end=0.02", "--out", out)
    assert proc.returncode == 2
    assert f"{out} holds a run already (status complete, scene hydrostatic_tank)" in proc.stderr
    assert "--overwrite" in proc.stderr
    assert (out / "run.h5").read_bytes() == before and (out / "checkpoint.h5").is_file()
    # a start that fails (the scene compiles to no particle) with --overwrite loses nothing either
    bad = run_cli("run", *TANK, "--set", "t_end=0.02", "--set", "resolution=0.5", "--out", out, "--overwrite")
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert (out / "run.h5").read_bytes() == before and (out / "checkpoint.h5").is_file()
    ok = run_cli("run", *TANK, "--set", "t_end=0.04", "--out", out, "--overwrite")
    assert ok.returncode == 0, ok.stderr
    assert weirsph.Result(out).series["time"][-1] == pytest.approx(0.04)
    assert not (out / "checkpoint.h5").exists()  # it belonged to the run replaced


def test_an_empty_out_is_refused(tmp_path):
    proc = subprocess.run(weirsph_cmd() + ["run", *TANK, "--set", "t_end=0.02", "--out", ""], cwd=tmp_path,
                          capture_output=True, text=True, env=ENV)
    assert proc.returncode == 2 and "--out '': give an output directory" in proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_the_api_keeps_a_finished_run_too(tmp_path):
    scene = weirsph.load_scene("hydrostatic_tank", resolution=10, t_end=0.02)
    weirsph.run(scene, tmp_path, quiet=True)
    with pytest.raises(RunDirectoryError, match="holds a run already"):
        weirsph.run(scene, tmp_path, quiet=True)
    weirsph.run(scene, tmp_path, quiet=True, overwrite=True)
    assert weirsph.Result(tmp_path).status == "complete"


# ---------------------------------------------------------------------------- write failures
def test_a_write_error_ends_the_run_with_its_cause_and_a_readable_file(tmp_path, monkeypatch):
    """A simulated ENOSPC at the 4th frame: WriteFailed naming the cause, run.h5 readable with
    status 'failed' and the 3 frames before it, the last good state checkpointed, and a
    resume (space back) continues the run to its end."""
    real = RunWriter._write_frame
    calls = []

    def failing(self, t, step, store):
        calls.append(t)
        if len(calls) == 4:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(self, t, step, store)

    monkeypatch.setattr(RunWriter, "_write_frame", failing)
    scene = weirsph.load_scene("hydrostatic_tank", resolution=10, t_end=0.1, output_interval=0.01)
    with pytest.raises(WriteFailed, match=r"writing frame 3 of run.h5 failed: No space left on device"):
        weirsph.run(scene, tmp_path, quiet=True)
    r = weirsph.Result(tmp_path)
    assert r.status == "failed" and "No space left on device" in r.message
    assert len(r) == 3 and r.frame(-1).time == pytest.approx(0.02)
    ckpt = checkpoint.load(tmp_path)
    assert ckpt.reason == "failed" and ckpt.t >= 0.02
    assert not (tmp_path / LOCK).exists() and not (tmp_path / RESERVE).exists()
    monkeypatch.setattr(RunWriter, "_write_frame", real)
    weirsph.resume(tmp_path, quiet=True)
    r = weirsph.Result(tmp_path)
    assert r.status == "complete" and len(r) == 11


def _tmpfs(path: Path, size: str) -> bool:
    path.mkdir()
    try:
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                              capture_output=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0


def fill(disk: Path, leave: int) -> Path:
    """Take all but ``leave`` bytes of the disk with one file (allocated at once, so that space
    freed later is not taken by it)."""
    filler = disk / "filler"
    fd = os.open(filler, os.O_CREAT | os.O_WRONLY)
    try:
        os.posix_fallocate(fd, 0, shutil.disk_usage(disk).free - leave)
    finally:
        os.close(fd)
    return filler


@pytest.fixture
def small_disk(tmp_path):
    disk = tmp_path / "disk"
    if not _tmpfs(disk, "16m"):
        pytest.skip("cannot mount a tmpfs here (needs root)")
    yield disk
    subprocess.run(["umount", "-l", str(disk)], capture_output=True)


def test_a_full_disk_ends_the_run_with_its_cause(small_disk):
    """A disk that fills while the run writes (a file takes all but 128 KiB after the first
    frame): exit 1 with 'No space left on device' on one line, no traceback, no crash (before:
    a segmentation fault after h5py tracebacks, run.h5 left 'running'); run.h5 readable with
    status 'failed', the last good state checkpointed, and the run resumes once space is back."""
    out = small_disk / "r"
    # the run is held (after its first frame) while the disk fills: a disk that fills under a
    # write already under way (between the room check and HDF5's last byte) is the crash the
    # check exists to avoid, and a filler racing the run would make one now and then
    proc = start_held(0, "run", *TANK, "--set", "t_end=0.5", "--set", "output_interval=0.005", "--out", out,
                      "--checkpoint-every", "100")
    try:
        filler = fill(small_disk, leave=128 << 10)
    finally:
        os.kill(proc.pid, signal.SIGCONT)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 1, stderr
    assert "No space left on device" in stderr and "Traceback" not in stderr and stderr.count("\n") == 1
    assert "keeps the frames written before it (status failed)" in stderr
    r = weirsph.Result(out)
    assert r.status == "failed" and len(r) >= 1
    assert checkpoint.load(out).reason == "failed"
    filler.unlink()
    done = run_cli("resume", out, "--t-end", "0.05")
    assert done.returncode == 0, done.stderr
    assert weirsph.Result(out).status == "complete"


def test_a_disk_filled_by_a_racing_writer_ends_the_run_cleanly_every_time(small_disk):
    """Another process fills the disk while the run writes (16 KiB blocks until the disk is
    full, started at a different moment after the first frame each time): every time exit 1
    with one line, run.h5 readable with status 'failed', a checkpoint of the last good state
    that resumes once space is back (before: 3 of 12 tries wrote the message and died of
    SIGSEGV in HDF5's clean-up, when the filler took the reserve freed for closing)."""
    import random

    pick = random.Random(12)
    for trial in range(8):
        out = small_disk / f"r{trial}"
        proc = start_cli("run", *TANK, "--set", "t_end=0.5", "--set", "output_interval=0.005", "--out", out,
                         "--checkpoint-every", "100")
        wait_for_frames(out, 1, proc)
        time.sleep(pick.uniform(0.0, 0.3))
        filler = small_disk / "filler"
        with open(filler, "wb", buffering=0) as f:
            block = b"\1" * (16 << 10)
            with pytest.raises(OSError):
                while True:
                    f.write(block)
        stdout, stderr = proc.communicate(timeout=300)
        assert proc.returncode == 1 and stderr.count("\n") == 1 and "Traceback" not in stderr, (trial, stderr)
        assert "No space left on device" in stderr or "short write" in stderr, stderr
        last = checkpoint.load(out)
        assert status_of(out) == "failed" and last.reason == "failed"
        st = (out / "run.h5").stat()
        assert st.st_blocks * 512 - st.st_size < 64 << 10    # the room kept for closing given back
        filler.unlink()
        done = run_cli("resume", out, "--t-end", f"{last.t + 0.02:.6f}")
        assert done.returncode == 0 and status_of(out) == "complete", (trial, done.stderr)
        shutil.rmtree(out)


def _limit_file_size(nbytes: int):
    """A preexec_fn: files of at most ``nbytes`` (RLIMIT_FSIZE, ``ulimit -f``), SIGXFSZ ignored,
    so that a write beyond the limit fails with EFBIG instead of killing the process."""
    def limit():
        signals_as_from_a_terminal()
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return limit


def test_a_file_size_limit_ends_the_run_like_a_full_disk(tmp_path):
    """A disk full without root: the run's files may not grow past 5 MiB (``ulimit -f``), which
    run.h5 reaches after about 70 of its 501 frames.  The same clean ending as a full disk:
    exit 1, one line naming the cause (File too large) and saying the frames are kept, no
    traceback, run.h5 readable with status 'failed' and its frames whole, the last good state
    checkpointed, the directory released, and a resume without the limit continues the run
    (before: h5py tracebacks, 'could not write the checkpoint', SIGSEGV; fallocate's room is
    not counted against the limit, so the room check let HDF5 start writes it could not end)."""
    out = tmp_path / "r"
    proc = subprocess.run([*weirsph_cmd(), "run", *TANK, "--set", "t_end=1.0", "--set", "output_interval=0.002",
                           "--out", str(out), "--checkpoint-every", "100"],
                          capture_output=True, text=True, env=ENV, preexec_fn=_limit_file_size(5 << 20), timeout=600)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr
    assert "File too large" in proc.stderr and "ulimit -f" in proc.stderr, proc.stderr
    assert "keeps the frames written before it (status failed)" in proc.stderr
    r = weirsph.Result(out)
    assert r.status == "failed" and "File too large" in r.message
    assert 1 <= len(r) < 501
    assert r.frame(len(r) - 1).x.size == r.frame(0).x.size  # the last frame kept is whole
    last = checkpoint.load(out)
    assert last.reason == "failed" and last.loop["n_frames"] == len(r)
    assert not (out / LOCK).exists() and not (out / RESERVE).exists()
    done = run_cli("resume", out, "--t-end", f"{last.t + 0.01:.6f}", "--threads", "1", "--no-progress")
    assert done.returncode == 0, done.stderr
    assert status_of(out) == "complete" and frames_of(out) > len(r)


def test_a_run_gives_back_the_room_it_kept(tmp_path):
    """run.h5 keeps blocks allocated beyond its end while it is written (room for closing it
    after a full disk); a finished run holds none of them."""
    out = tmp_path / "r"
    weirsph.run(weirsph.load_scene("hydrostatic_tank", resolution=10, t_end=0.05), out, quiet=True, progress=False)
    st = (out / "run.h5").stat()
    assert st.st_blocks * 512 - st.st_size < 64 << 10


def test_without_fallocate_the_free_space_is_checked(tmp_path, monkeypatch):
    """Where the file system cannot allocate beyond a file's end, a write the disk has no room
    for is refused by the free space (statvfs) before HDF5 starts it, and the run's reserve is
    freed at once for closing."""
    from weirsph.io import output

    monkeypatch.setattr(output, "_fallocate_beyond_end", lambda fd, off, n: False)
    scene = weirsph.load_scene("hydrostatic_tank", resolution=10)
    c = compile_scene(scene)
    w = RunWriter(tmp_path, c, ["time"])
    assert not w.keeps_room
    freed = []
    w.on_write_failure = lambda: freed.append(1)
    real = os.statvfs
    monkeypatch.setattr(os, "statvfs", lambda p: type("S", (), {"f_bavail": 1, "f_frsize": 4096})())
    with pytest.raises(WriteFailed, match="No space left on device .*bytes free"):
        w.append_series({"time": [0.0]})
    assert w.broken and freed == [1]
    monkeypatch.setattr(os, "statvfs", real)
    w.close("failed")


def test_no_room_to_start_is_refused(small_disk):
    fill(small_disk, leave=1 << 20)
    proc = run_cli("run", *TANK, "--set", "t_end=0.02", "--out", small_disk / "r")
    assert proc.returncode == 2
    assert "no space to start a run" in proc.stderr or "more than the" in proc.stderr
    assert not (small_disk / "r" / "run.h5").exists() and not (small_disk / "r" / "run.lock").exists()


# ---------------------------------------------------------------------------- the problem's size
def _address_space_limit(nbytes: int):
    """A preexec_fn: at most ``nbytes`` of address space (RLIMIT_AS, ``ulimit -v``)."""
    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (nbytes, nbytes))
    return limit


@pytest.mark.parametrize("assignment, key", [
    ("resolution=1e9", "'resolution' = 1000000000.0"),
    ("domain.x=[-0.2, 2e6]", "domain x = [-0.2, 2000000.0]"),
    ("depth=1e-5", "'depth' = 1e-05"),
])
def test_a_problem_too_large_for_the_machine_is_refused_before_allocation(tmp_path, assignment, key):
    """Refused naming the numbers and the keys, before anything of the run is built (before: a
    MemoryError traceback asking for up to PiB, or the kernel's out-of-memory killer). Beyond
    10^8 lattice cells the validator refuses (its own geometry checks build the lattice);
    below, the problem size against the machine's memory (next test).  The refusal comes
    under a 4 GiB address-space limit, far below what any of these problems takes, so an
    attempt to allocate one would end in a MemoryError instead; nothing is printed on stdout
    (the first line comes once the run is built) and no directory is made."""
    out = tmp_path / "D"
    proc = subprocess.run([*weirsph_cmd(), "run", "hydrostatic_tank", "--set", assignment, "--out", str(out)],
                          capture_output=True, text=True, env=ENV, preexec_fn=_address_space_limit(4 * 2**30),
                          timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "MemoryError" not in proc.stderr, proc.stderr
    assert proc.stderr.count("\n") == 1 and proc.stdout == ""
    assert key in proc.stderr and "lattice cells" in proc.stderr and "lower the resolution" in proc.stderr
    assert not out.exists()


def test_a_problem_beyond_the_memory_is_refused_before_allocation(tmp_path):
    """Below the validator's cap, over the machine's memory: refused by the size estimate."""
    scene = weirsph.load_scene("hydrostatic_tank", resolution=2000)  # 2.3e7 cells
    size = estimate_problem(scene)
    with pytest.raises(weirsph.SceneError, match=r"resolution = 2000, depth = 0.5 m, domain .* more than the .* available"):
        system.check_problem_size(scene, memory=size.memory_bytes - 1)
    assert not (tmp_path / "D").exists()


def test_the_memory_limit_is_the_machines(tmp_path):
    """The same scene passes with room and is refused without."""
    scene = weirsph.load_scene("hydrostatic_tank", resolution=20)
    size = system.check_problem_size(scene, memory=10 * 2**30)
    with pytest.raises(weirsph.SceneError, match=r"resolution = 20, .* the run needs about .* lower 'resolution'"):
        system.check_problem_size(scene, memory=size.memory_bytes // 2)


def test_output_larger_than_the_free_disk_is_refused(tmp_path, monkeypatch):
    scene = weirsph.load_scene("hydrostatic_tank", resolution=20, output_interval=0.01)
    size = estimate_problem(scene)
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda p: real(p)._replace(free=size.output_bytes // 2))
    with pytest.raises(weirsph.SceneError, match=r"output_interval = 0.01 s: .* frames .* raise 'output_interval'"):
        system.check_problem_size(scene, tmp_path)


def test_the_free_space_check_counts_the_runs_reserve(tmp_path, monkeypatch):
    """The run writes its reserve file (room to close after a full disk) besides its output:
    a disk with room for the output but not for both is refused, one with room for both not."""
    scene = weirsph.load_scene("hydrostatic_tank", resolution=20, output_interval=0.01)
    size = estimate_problem(scene)
    need = size.output_bytes + system.reserve_bytes(size)
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda p: real(p)._replace(free=need - 1))
    with pytest.raises(weirsph.SceneError, match=r"and the run keeps .* in reserve, more than the"):
        system.check_problem_size(scene, tmp_path)
    monkeypatch.setattr(shutil, "disk_usage", lambda p: real(p)._replace(free=need))
    system.check_problem_size(scene, tmp_path)


@pytest.mark.parametrize("name, values", [
    ("hydrostatic_tank", {"resolution": 10, "t_end": 0.5, "output_interval": 0.01}),
    ("hydrostatic_tank", {"resolution": 30, "t_end": 0.3, "output_interval": 0.05}),
    ("dam_break", {"resolution": 10, "t_end": 0.3, "output_interval": 0.005}),
    ("sharp_crested_weir", {"resolution": 20, "t_end": 0.3, "output_interval": 0.02}),
])
def test_the_output_estimate_is_not_below_what_is_written(tmp_path, name, values):
    """The estimate the free-space check takes bounds the run's files from above (before: 1.67
    MiB estimated, 1.94 MiB written, the frames' own structure and the series not counted),
    and not by more than a factor of two."""
    scene = weirsph.load_scene(name, **values)
    est = estimate_problem(scene).output_bytes
    weirsph.run(scene, tmp_path / "r", quiet=True, progress=False)
    written = sum(p.stat().st_size for p in (tmp_path / "r").iterdir() if p.name in ("run.h5", "run.xdmf"))
    assert written <= est <= 2 * written, (written, est)


MEMINFO = """MemTotal:       24591316 kB
MemFree:        22853120 kB
MemAvailable:   23459284 kB
Buffers:           41204 kB
"""
STATUS = """Name:\tpython
VmPeak:\t  912344 kB
VmSize:\t  812344 kB
VmRSS:\t  102400 kB
"""


def test_the_memory_limits_are_read_from_their_files():
    """MemAvailable, a cgroup v2 limit less its use, and an address-space limit (ulimit -v)
    less the process's VmSize, each parsed from recorded text."""
    assert system.meminfo_available(MEMINFO) == 23459284 * 1024
    assert system.meminfo_available("MemTotal: 1 kB\n") == float("inf")
    assert system.cgroup_room("max\n", "123\n") == float("inf")
    assert system.cgroup_room("4294967296\n", "1073741824\n") == 3 * 2**30
    assert system.address_space_room(resource.RLIM_INFINITY, STATUS) == float("inf")
    assert system.address_space_room(4 * 2**30, STATUS) == 4 * 2**30 - 812344 * 1024


def test_an_address_space_limit_refuses_the_problem_by_name(tmp_path):
    """Under ``ulimit -v`` 4 GiB the tank at resolution 1500 (about 4.7 GiB) is refused naming
    the limit, before anything is allocated (before: a numpy _ArrayMemoryError traceback)."""
    out = tmp_path / "D"
    proc = subprocess.run([*weirsph_cmd(), "run", "hydrostatic_tank", "--set", "resolution=1500", "--out", str(out)],
                          capture_output=True, text=True, env=ENV, preexec_fn=_address_space_limit(4 * 2**30),
                          timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert "the address-space limit (ulimit -v)" in proc.stderr and "lower 'resolution'" in proc.stderr
    assert not out.exists()


def test_a_run_file_name_taken_by_a_directory_is_refused_plainly(tmp_path):
    """``DIR/run.h5`` a directory: not 'a run already', and --overwrite does not try to
    replace it (before: exit 1 from the replacement); nothing in DIR is touched."""
    out = tmp_path / "D"
    (out / "run.h5").mkdir(parents=True)
    (out / "run.h5" / "keep").write_text("mine", encoding="utf-8")
    for extra in ((), ("--overwrite",)):
        proc = run_cli("run", *TANK, "--set", "t_end=0.01", "--out", out, *extra)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
        assert "run.h5 is a directory, not a run's file" in proc.stderr and "holds a run" not in proc.stderr
    assert (out / "run.h5" / "keep").read_text(encoding="utf-8") == "mine" and not (out / LOCK).exists()


@pytest.mark.parametrize("name", sorted(weirsph.builtin_scenes()))
@pytest.mark.parametrize("resolution", [20, 40])
def test_the_particle_estimate_is_within_a_factor_of_the_count(name, resolution):
    """The estimate (geometry only, no array) against the particles compile_scene makes."""
    scene = weirsph.load_scene(name, resolution=resolution)
    est = estimate_problem(scene)
    n = compile_scene(scene).store.n
    assert 0.6 < est.particles / n < 1.6, (est.particles, n)


def test_the_size_is_printed_with_the_first_line(tmp_path):
    proc = run_cli("run", *TANK, "--set", "t_end=0.02", "--out", tmp_path / "D")
    assert proc.returncode == 0, proc.stderr
    first = proc.stdout.splitlines()[0]
    assert first.startswith("weirsph: hydrostatic_tank: about ") and "particles" in first
    assert "of memory" in first and "frames" in first and "of output" in first


# ---------------------------------------------------------------------------- two Ctrl-C
def test_a_second_signal_never_interrupts():
    """The first signal interrupts; every later one is held back (before, a second Ctrl-C
    landing in the loop's clean-up left run.h5 'running' without its checkpoint)."""
    guard = orchestration._SignalGuard()
    with pytest.raises(KeyboardInterrupt):
        guard._handler(signal.SIGINT, None)
    guard._handler(signal.SIGINT, None)  # must not raise
    guard._handler(signal.SIGTERM, None)
    with guard.writing():
        pass  # a held-back signal is not raised again after the first
    assert guard.pending


def test_a_signal_held_during_a_write_counts_as_the_first():
    guard = orchestration._SignalGuard()
    with pytest.raises(KeyboardInterrupt):
        with guard.writing():
            guard._handler(signal.SIGINT, None)
    guard._handler(signal.SIGINT, None)  # the second: held back


@pytest.mark.parametrize("gap", [0.0, 0.0003, 0.002, 0.02, 0.2])
def test_two_quick_interrupts_leave_an_interrupted_run_and_its_checkpoint(tmp_path, gap):
    out = tmp_path / "D"
    proc = start_cli("run", *TANK, "--set", "t_end=5", "--set", "output_interval=0.01", "--out", out,
                     "--checkpoint-every", "100")
    wait_for_frames(out, 3, proc)
    proc.send_signal(signal.SIGINT)
    if gap:
        time.sleep(gap)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert status_of(out) == "interrupted"
    assert checkpoint.load(out).reason == "interrupted"
    assert not (out / LOCK).exists()
