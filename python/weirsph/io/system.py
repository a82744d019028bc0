"""What the operating system leaves a run: memory and disk, probed before anything is allocated.

A run is refused before its first array exists when the scene needs more memory than the
process may still take (:func:`available_memory`: the least of MemAvailable, the cgroup's
``memory.max`` and the address-space limit, each read from its file) or more disk than its
output directory's file system has free (:func:`check_problem_size`), so that a scene too
large for the machine fails with a message naming the keys to change, not with a
MemoryError or a full disk half-way through.  The run directory's claim and its reserve file
are :mod:`weirsph.io.rundir`'s.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from ..compile import ProblemSize, estimate_problem, size_text
from ..scene import Scene, SceneError

__all__ = ["meminfo_available", "cgroup_room", "address_space_room", "memory_limits", "available_memory",
           "check_problem_size", "reserve_bytes"]


def meminfo_available(text: str) -> float:
    """MemAvailable of /proc/meminfo's text [bytes] (inf if it has none)."""
    for line in text.splitlines():
        if line.startswith("MemAvailable:"):
            return int(line.split()[1]) * 1024   # the kernel writes kB
    return math.inf


def cgroup_room(limit: str, current: str) -> float:
    """What a cgroup v2 memory limit leaves [bytes]: memory.max less memory.current (inf for
    "max")."""
    limit = limit.strip()
    if limit == "max":
        return math.inf
    return int(limit) - int(current.strip())


def address_space_room(limit: int, status: str) -> float:
    """What an address-space limit (RLIMIT_AS, ``ulimit -v``) of ``limit`` bytes leaves the
    process whose /proc/self/status is ``status`` [bytes]: the limit less its VmSize (inf
    for no limit)."""
    import resource

    if limit == resource.RLIM_INFINITY or limit < 0:
        return math.inf
    used = 0
    for line in status.splitlines():
        if line.startswith("VmSize:"):
            used = int(line.split()[1]) * 1024
            break
    return limit - used


def memory_limits() -> dict[str, float]:
    """The limits on the memory this process may still take [bytes], by name: MemAvailable,
    the cgroup's memory.max and the address-space limit (``ulimit -v``), each that applies."""
    out = {}
    try:
        out["available memory (MemAvailable)"] = meminfo_available(Path("/proc/meminfo").read_text(encoding="utf-8"))
    except (OSError, ValueError, IndexError):
        pass
    try:
        out["the cgroup's memory limit (memory.max)"] = cgroup_room(Path("/sys/fs/cgroup/memory.max").read_text(encoding="utf-8"),
                                                                    Path("/sys/fs/cgroup/memory.current").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        pass
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        status = Path("/proc/self/status").read_text(encoding="utf-8") if Path("/proc/self/status").exists() else ""
        out["the address-space limit (ulimit -v)"] = address_space_room(soft, status)
    except (ImportError, OSError, ValueError):
        pass
    return {k: v for k, v in out.items() if v != math.inf}


def available_memory() -> tuple[int, str]:
    """Bytes of memory this process may still take, the least of :func:`memory_limits`, and
    that limit's name (2^62 and "available memory" where none applies, as off Linux)."""
    limits = memory_limits()
    if not limits:
        return 2**62, "available memory"
    name = min(limits, key=limits.get)
    return int(max(limits[name], 0)), name


def check_problem_size(scene: Scene, out: str | os.PathLike | None = None, memory: int | None = None) -> ProblemSize:
    """The scene's :class:`weirsph.compile.ProblemSize`; a :class:`weirsph.scene.SceneError`
    naming the numbers and the key to change if it needs more memory than is available
    (``memory`` [bytes], default :func:`available_memory`) or more disk than ``out``'s file
    system has free."""
    size = estimate_problem(scene)
    which = "available"
    if memory is None:
        memory, name = available_memory()
        which = f"that {name} leaves"
    if size.memory_bytes > memory:
        (x0, x1), (z0, z1) = scene["domain"]["x"], scene["domain"]["z"]
        raise SceneError(
            f"resolution = {scene['resolution']:g}, depth = {scene['depth']:g} m, domain {x1 - x0:.3g} x "
            f"{z1 - z0:.3g} m: the run needs about {size_text(size.memory_bytes)} of memory ({size.lattice_cells:.3g} "
            f"lattice cells at dx = depth/resolution = {size.dx:.3g} m, about {size.particles:.3g} particles), "
            f"more than the {size_text(memory)} {which}; lower 'resolution' or shrink 'domain'"
        )
    if out is not None:
        import shutil

        probe = Path(out)
        while not probe.exists() and probe != probe.parent:
            probe = probe.parent
        try:
            free = shutil.disk_usage(probe).free
        except OSError:
            free = None
        reserve = reserve_bytes(size)   # the run's own reserve file, kept for closing after a full disk
        if free is not None and size.output_bytes + reserve > free:
            raise SceneError(
                f"output_interval = {scene['output_interval']:g} s: {size.frames:,} frames of about "
                f"{size.particles:,} particles need about {size_text(size.output_bytes)} in {out}, and the run "
                f"keeps {size_text(reserve)} in reserve, more than the {size_text(free)} free there; raise "
                f"'output_interval', shorten 't_end' or write elsewhere"
            )
    return size


def reserve_bytes(size: ProblemSize) -> int:
    """Space set aside for closing a run whose disk filled: a checkpoint of the last good
    state (about 250 B a particle, twice for growth) and 1 MiB for the run file's close."""
    return int(min(max(4 << 20, (1 << 20) + 2 * 250 * size.particles), 256 << 20))

