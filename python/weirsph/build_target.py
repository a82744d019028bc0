"""The Fortran core's build target against the CPU that runs it.

``-Dcpu=native`` (the default) builds the core for the machine that compiles it; a wheel
built on an AVX-512 machine and installed on an AVX2 one would stop at its first AVX-512
instruction with an illegal-instruction fault.  ``weirsph.core`` calls :func:`refuse_foreign_build`
before it loads the core: the build's instruction sets (``weirsph._target``, written by
``fortran/target_features.py`` when meson configures) are compared with the CPU's flags in
/proc/cpuinfo, and a core that needs any the CPU lacks is refused with the rebuild command.
Where /proc/cpuinfo cannot be read (not Linux) nothing is checked.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["BuildTargetError", "cpu_flags", "cpu_model", "missing_instructions", "refuse_foreign_build"]

REBUILD = ("pip install --no-build-isolation --force-reinstall -Csetup-args=-Dcpu=native .  "
           "(or -Csetup-args=-Dcpu=x86-64-v3 for a build that runs on any AVX2 machine, "
           "-Csetup-args=-Dcpu=x86-64 on any x86-64)")


class BuildTargetError(ImportError):
    """The core was built for instructions this CPU does not have."""


def cpu_flags(cpuinfo: str) -> set[str]:
    """The instruction-set flags of the first processor in /proc/cpuinfo's text."""
    for line in cpuinfo.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "flags":
            return set(value.split())
    return set()


def cpu_model(cpuinfo: str) -> str:
    for line in cpuinfo.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "model name":
            return value.strip()
    return "this CPU"


def missing_instructions(features, flags: set[str]) -> list[str]:
    """The build's features (/proc/cpuinfo names) that the CPU's ``flags`` lack."""
    return sorted(f for f in features if f not in flags)


def refuse_foreign_build(target=None, cpuinfo: str | None = None) -> None:
    """Raise :class:`BuildTargetError` if the core (``target``: a module or object with
    TARGET, CPU_OPTION and FEATURES; default ``weirsph._target``) needs instructions that the
    CPU (``cpuinfo``: the text of /proc/cpuinfo, read when None) lacks."""
    if target is None:
        try:
            from . import _target as target
        except ImportError:   # a build without the record (an older build tree): nothing to compare
            return
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text(encoding="utf-8")
        except OSError:
            return
    flags = cpu_flags(cpuinfo)
    if not flags:
        return
    missing = missing_instructions(target.FEATURES, flags)
    if missing:
        raise BuildTargetError(
            f"weirsph's Fortran core was built for -march={target.TARGET} (meson option cpu = "
            f"{target.CPU_OPTION!r}), which uses instructions that {cpu_model(cpuinfo)} lacks: "
            f"{', '.join(missing)}. Rebuild it on this machine from the source tree: {REBUILD}")
