"""What a run's validated scene (:attr:`weirsph.Result.scene`) says about its hydraulics: the
weir and its crest, a gate wall built from plates and its openings, the plates through a
section, the extent of the initial water, the imposed inflow discharge, the head h0 of the
nappe units and the level gauge.  Every default comes from the scene's validation, none is
guessed here."""

from __future__ import annotations

import math

import numpy as np

from ..compile import lattice_crest
from ..io.output import RunFileError
from ..scene import nappe_h0 as scene_nappe_h0
from ..scene import plate_rect, table_value

__all__ = ["gravity", "probes", "weir", "need_weir", "inflow_discharge", "nappe_h0", "gate_geometry", "plates_at",
           "fluid_extent", "level_gauge", "need_series"]


def gravity(result) -> float:
    """|g| of the run [m/s^2]."""
    return math.hypot(float(result.parameters["gx"]), float(result.parameters["gz"]))


def probes(result, kind: str) -> list[dict]:
    """The scene's probes of one type ('gauge', 'discharge', 'nappe', 'profile')."""
    return [p for p in result.scene["probe"] if p["type"] == kind]


def weir(result) -> dict | None:
    """The scene's weir as the lattice builds it (:func:`weirsph.compile.lattice_crest`, the
    one crest of every output): x (upstream face = crest edge), bed (as drawn), height w =
    crest_z - bed and crest_z [m], or None."""
    w = result.scene["weir"]
    if not w:
        return None
    x, crest_z = lattice_crest(result.scene)
    return {"x": float(x), "bed": float(w["bed"]), "height": float(crest_z) - float(w["bed"]),
            "crest_z": float(crest_z)}


def need_weir(result, figure: str) -> dict:
    """:func:`weir`, or a RunFileError naming the figure (or measurement) that needs it."""
    w = weir(result)
    if w is None:
        raise RunFileError(f"{result.path}: figure {figure!r} needs a [weir] in the scene, and "
                           f"{result.scene_name!r} has none")
    return w


def need_series(result, name: str, figure: str) -> np.ndarray:
    """The series ``name``, or a RunFileError naming the figure that needs it."""
    s = result.series.get(name)
    if s is None or s.size == 0:
        raise RunFileError(f"{result.path}: figure {figure!r} needs the series {name!r}, which the run lacks")
    return s


def inflow_discharge(result, t):
    """Discharge per unit width imposed at the inflow [m^2/s] at the times t (array), or None.

    ``discharge`` if the scene gives it, else ``velocity`` x ``depth`` where both are numbers or
    tables; else (a measured depth) the product of the inflow_velocity and inflow_depth series.
    """
    inflow = result.scene["inflow"]
    if not inflow:
        return None
    t = np.asarray(t, dtype=float)

    def table(v):
        return np.array([table_value(v, float(tt)) for tt in t])

    if inflow["discharge"] is not None:
        return table(inflow["discharge"])
    vel, depth = inflow["velocity"], inflow["depth"]
    if vel is not None and isinstance(depth, (int, float, list)):
        return table(vel) * table(depth)
    s = result.series
    if "inflow_velocity" in s and "inflow_depth" in s:
        n = min(s["inflow_velocity"].size, s["inflow_depth"].size, t.size)
        return np.concatenate([s["inflow_velocity"][:n] * s["inflow_depth"][:n], np.full(t.size - n, np.nan)])
    return None


def nappe_h0(result, probe: dict | None = None) -> float:
    """h0 of the nappe units [m]: the probe's own h0, else the Rehbock head of the inflow
    discharge (:func:`weirsph.scene.nappe_h0`, as the probe computed it during the run)."""
    if probe is not None and probe["h0"] is not None:
        return float(probe["h0"])
    need_weir(result, "nappe units")
    inflow = result.scene["inflow"]
    if not inflow or inflow["discharge"] is None:
        raise RunFileError(f"{result.path}: no h0 for the nappe units: the scene has no inflow discharge "
                           "and the nappe probe gives no h0")
    return scene_nappe_h0(result.scene.data, {"h0": None})


def gate_geometry(result) -> dict | None:
    """A weir wall with gate openings built from plates (METHOD §7.3), or None.

    The plates that stay (no ``remove_at``) at one abscissa form the wall: its crest is the top
    of the highest one and every gap between them is an opening (z0, z1).  The bed is the lowest
    fluid elevation.  Only the abscissa with the most plates that stay is considered.
    """
    plates = [p for p in result.scene["plate"] if p["remove_at"] is None]
    if not plates:
        return None
    by_x: dict[float, list] = {}
    for p in plates:
        by_x.setdefault(float(p["x"]), []).append(sorted(float(v) for v in p["z"]))
    x, spans = max(by_x.items(), key=lambda kv: len(kv[1]))
    spans.sort()
    openings = [(a[1], b[0]) for a, b in zip(spans, spans[1:]) if b[0] > a[1]]
    if not openings:
        return None
    bed = fluid_extent(result)[2]
    crest = max(s[1] for s in spans)
    if not crest > bed:
        return None
    return {"x": x, "bed": bed, "crest_z": crest, "height": crest - bed, "openings": openings}


def plates_at(result, x0: float) -> list[tuple[float, float]]:
    """z-ranges [m] of the plates that stay (no remove_at) and contain the section x = x0."""
    sc = result.scene
    out = []
    for p in sc["plate"]:
        if p["remove_at"] is not None:
            continue
        r = plate_rect(sc.data, p)
        if r.x0 <= x0 <= r.x1:
            out.append((float(r.z0), float(r.z1)))
    return out


def fluid_extent(result) -> tuple[float, float, float, float]:
    """(x0, x1, z0, z1) [m] of the scene's initial fluid blocks."""
    xs, zs = [], []
    for b in result.scene["fluid"]:
        if b["shape"] == "polygon":
            pts = np.asarray(b["points"], dtype=float)
            xs += [pts[:, 0].min(), pts[:, 0].max()]
            zs += [pts[:, 1].min(), pts[:, 1].max()]
        else:
            xs += list(b["x"])
            zs += list(b["z"])
    if not xs:
        raise RunFileError(f"{result.path}: the scene has no fluid block")
    return float(min(xs)), float(max(xs)), float(min(zs)), float(max(zs))


def level_gauge(result) -> str | None:
    """The level gauge of a run: 'level', else the steady-stop level gauge, else the first gauge."""
    if "level" in result.series:
        return "level"
    stop = result.scene["steady_stop"]
    if stop and stop["level"] in result.series:
        return stop["level"]
    for p in probes(result, "gauge"):
        if p["name"] in result.series:
            return p["name"]
    return None
