"""The wall cores: the regions behind the first dummy layer of the walls present now, where
a water particle has leaked through a wall (:func:`weirsph.solver.health.check_containment`).

A rectangular wall's core is its rectangle as the lattice builds it (each edge on its nearest
lattice line) shrunk by dx/2 on every side; the polygon walls' core is their union shrunk by
dx/2 (a mitred inward offset), behind the first of the layers that follow their boundary.
Both follow from the scene and the time alone: a gate that goes changes them.
"""

from __future__ import annotations

import shapely

from ..scene import Scene
from ..scene.geometry import PolygonSolid, built_line

__all__ = ["rectangle_cores", "polygon_core"]


def rectangle_cores(scene: Scene, dx: float, t: float) -> list[tuple[float, float, float, float]]:
    """(x0, x1, z0, z1) of each rectangular wall or plate present at time t [s], as the
    lattice of spacing ``dx`` [m] builds it, shrunk by dx/2 [m]."""
    half = 0.5 * dx
    ox, oz = scene.lattice_origin
    return [(built_line(r.x0, dx, ox) + half, built_line(r.x1, dx, ox) - half,
             built_line(r.z0, dx, oz) + half, built_line(r.z1, dx, oz) - half)
            for r in (s.bounds() for s in scene.solids(t) if not isinstance(s, PolygonSolid))]


def polygon_core(scene: Scene, dx: float, t: float):
    """The polygon walls present at time t [s] shrunk by dx/2 [m], as a prepared shapely
    geometry; None where there are none or nothing is left of them."""
    polys = [s.polygon for s in scene.solids(t) if isinstance(s, PolygonSolid)]
    if not polys:
        return None
    core = shapely.union_all(polys).buffer(-0.5 * dx, join_style="mitre", mitre_limit=10.0)
    if core.is_empty:
        return None
    shapely.prepare(core)
    return core
