"""Scene geometry: the solids (walls and plates) behind one small interface, and fluid blocks.

Every check of :mod:`weirsph.scene.validate` and every lattice operation of
:mod:`weirsph.compile` sees a solid only through :class:`Solid`: which lattice points it
holds (:meth:`Solid.contains`, vectorised), its bounding box, its label, kind and index, when
it goes (``remove_at``), the opening it leaves to another solid, the strips behind its
faces where its dummy layers continue when it is thinner than ``wall_layers`` dx
(:meth:`Solid.backing_strips`), how its dummies are placed (:attr:`Solid.follows_boundary`),
the region behind its first dummy layer that the run's containment check watches
(:meth:`Solid.containment_core`) and the outline a figure draws of it (:meth:`Solid.outline`).
:class:`RectSolid` implements it for the rectangles of ``[[wall]]`` and ``[[plate]]``,
:class:`PolygonSolid` for the polygons of ``[[wall]]`` and the bevelled plates (its
predicates, areas and distances from shapely).  A scene with a polygon gets dummies that
follow its solids' boundary (:func:`boundary_layers`) instead of lattice cells.  The particle
spacing of a scene, dx = depth/resolution, is :func:`spacing`'s.

Dummy layers behind a thin wall (:func:`backing`): a wall face needs ``wall_layers`` lattice
layers of dummies behind it to cover the kernel support (METHOD §4).  A wall thinner than
that in x or z keeps its own cells and continues, for the dummies only, into the strip of
depth ``wall_layers`` dx behind the face away from the fluid, where that strip lies outside
the domain (the lattice padding, which no particle may occupy) or inside other solids.  A
strip that reaches into the domain's open space is never used, so a wall with fluid on both
sides must be thick enough itself (or be a ``[[plate]]``, whose thin form has dummies on each
face, ``fortran/thin_plates.f90``).
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import shapely

from .. import portable as pm

__all__ = ["spacing", "Rect", "Solid", "RectSolid", "PolygonSolid", "FluidShape", "solids_of", "plate_rect", "backing",
           "polygon_area", "FluidReach", "lattice_axes", "lattice_origin", "structure_lines", "StructureLine",
           "lattice_fit", "fitting_resolutions", "built_line", "STRUCTURE_TOLERANCE", "narrowest_width", "boundary_layers", "ring_points",
           "solid_union", "boundary_core", "CORNER_ANGLE", "outline_points", "ARC_SAGITTA", "ogee_outline", "wes_crest_z",
           "WES_UPSTREAM", "wall_outline", "wes_upstream", "bevelled_plate_points"]


def spacing(data: dict) -> float:
    """The particle spacing dx = depth/resolution of a scene table [m] (also the smoothing
    length): the one place it is derived, so that every part of a run agrees on it to the bit."""
    return data["depth"] / data["resolution"]


@dataclass(frozen=True)
class Rect:
    """An axis-aligned rectangle [x0, x1] x [z0, z1] [m]."""

    x0: float
    x1: float
    z0: float
    z1: float

    def overlap_area(self, other: "Rect") -> float:
        w = min(self.x1, other.x1) - max(self.x0, other.x0)
        h = min(self.z1, other.z1) - max(self.z0, other.z0)
        return max(w, 0.0) * max(h, 0.0)

    def inside(self, other: "Rect", tol: float = 0.0) -> bool:
        return (
            self.x0 >= other.x0 - tol
            and self.x1 <= other.x1 + tol
            and self.z0 >= other.z0 - tol
            and self.z1 <= other.z1 + tol
        )

    def contains(self, x, z):
        """Points strictly inside (a lattice cell whose centre is inside), vectorised."""
        return (x > self.x0) & (x < self.x1) & (z > self.z0) & (z < self.z1)

    def samples(self, step: float) -> tuple[np.ndarray, np.ndarray]:
        """Points at the centres of a grid of spacing <= step covering the rectangle."""
        nx = max(1, int(np.ceil((self.x1 - self.x0) / step)))
        nz = max(1, int(np.ceil((self.z1 - self.z0) / step)))
        xs = self.x0 + (np.arange(nx) + 0.5) * (self.x1 - self.x0) / nx
        zs = self.z0 + (np.arange(nz) + 0.5) * (self.z1 - self.z0) / nz
        X, Z = np.meshgrid(xs, zs, indexing="ij")
        return X.ravel(), Z.ravel()


def polygon_area(pts) -> float:
    """Signed area of a polygon [[x, z], ...] (shoelace) [m^2]."""
    a = 0.0
    for (x0, z0), (x1, z1) in zip(pts, pts[1:] + pts[:1]):
        a += x0 * z1 - x1 * z0
    return 0.5 * a


class Solid(ABC):
    """A wall or a plate: what the checks and the lattice need to know of it."""

    kind: str                   #: "wall" or "plate"
    index: int                  #: position in the scene's list of that kind
    name: str | None
    remove_at: float | None     #: time it goes [s] (a gate), None if it stays
    rect: Rect | None = None    #: its rectangle [m] where it is one, None for a polygon
    #: how its dummies are placed: False, in the lattice's cells inside it, the layers behind
    #: its faces (:func:`weirsph.compile.wall_dummies`); True, in layers that follow the
    #: boundary of the scene's solids together, off the lattice (:func:`boundary_layers`).
    #: One solid that follows its boundary, present or not yet gone, puts every solid's
    #: dummies so.
    follows_boundary: bool = False

    @property
    def label(self) -> str:
        """How messages name it: ``wall[2] ('right')``."""
        return f"{self.kind}[{self.index}]" + (f" ('{self.name}')" if self.name else "")

    def present(self, t: float) -> bool:
        """Whether it stands at time t [s]."""
        return self.remove_at is None or self.remove_at > t

    @abstractmethod
    def contains(self, x, z):
        """Boolean array: the points (x, z) [m] strictly inside (lattice cell centres)."""

    @abstractmethod
    def bounds(self) -> Rect:
        """The bounding box [m]."""

    @abstractmethod
    def shape(self):
        """It as a shapely geometry [m]."""

    @abstractmethod
    def containment_core(self, dx: float, origin: tuple[float, float]) -> tuple[float, float, float, float] | None:
        """(x0, x1, z0, z1) [m] of the region behind its first dummy layer on the lattice of
        spacing ``dx`` [m] and origin ``origin`` [m], where a water particle has leaked
        through it; None for a solid whose dummies follow the boundary, whose region is that
        of all such solids together, shrunk by dx/2 (:func:`boundary_core`)."""

    @abstractmethod
    def outline(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(x, z) [m] of the outline a figure of the particles draws of it, or None where its
        dummies, squares on the lattice's cells, show its shape themselves."""

    @abstractmethod
    def thickness(self) -> float:
        """Its smallest size [m]: what must hold at least one lattice row or column."""

    @abstractmethod
    def overlap_area(self, rect: Rect) -> float:
        """Area [m^2] it shares with a rectangle."""

    @abstractmethod
    def opening(self, other: "Solid") -> float | None:
        """Width [m] of the opening between it and another solid where they face each other
        (one above the other, or side by side), None where they do not face."""

    @abstractmethod
    def backing_strips(self, dx: float, layers: int) -> list[tuple[str, Rect]]:
        """(face, strip) behind each face across which it is thinner than ``layers`` dx: the
        regions into which its dummy layers may continue (:func:`backing`)."""

    def thin_plate(self, wall_layers: int) -> bool:
        """Whether it is a plate thinner than ``wall_layers`` columns: dummies on each face
        (``fortran/thin_plates.f90``) instead of dummy cells inside it."""
        return False


class RectSolid(Solid):
    """A rectangular wall or plate."""

    def __init__(self, kind: str, index: int, rect: Rect, name: str | None = None,
                 remove_at: float | None = None, layers: int | None = None):
        self.kind, self.index, self.rect = kind, index, rect
        self.name, self.remove_at = name, remove_at
        self.layers = layers    #: a plate's thickness in lattice columns

    def __repr__(self) -> str:
        return f"RectSolid({self.label}, {self.rect})"

    def contains(self, x, z):
        return self.rect.contains(x, z)

    def bounds(self) -> Rect:
        return self.rect

    def shape(self):
        r = self.rect
        return shapely.box(r.x0, r.z0, r.x1, r.z1)

    def containment_core(self, dx: float, origin: tuple[float, float]) -> tuple[float, float, float, float]:
        """Its rectangle as the lattice builds it (each edge on its nearest lattice line,
        :func:`built_line`), shrunk by dx/2 on every side [m]."""
        r, half = self.rect, 0.5 * dx
        ox, oz = origin
        return (built_line(r.x0, dx, ox) + half, built_line(r.x1, dx, ox) - half,
                built_line(r.z0, dx, oz) + half, built_line(r.z1, dx, oz) - half)

    def outline(self) -> None:
        return None

    def thickness(self) -> float:
        r = self.rect
        return min(r.x1 - r.x0, r.z1 - r.z0)

    def overlap_area(self, rect: Rect) -> float:
        return self.rect.overlap_area(rect)

    def opening(self, other: Solid) -> float | None:
        if isinstance(other, PolygonSolid):
            return other.opening(self)
        a, b = self.rect, other.bounds()
        if min(a.x1, b.x1) - max(a.x0, b.x0) > 0:      # one above the other
            return max(b.z0 - a.z1, a.z0 - b.z1)
        if min(a.z1, b.z1) - max(a.z0, b.z0) > 0:      # side by side
            return max(b.x0 - a.x1, a.x0 - b.x1)
        return None

    def backing_strips(self, dx: float, layers: int) -> list[tuple[str, Rect]]:
        r, d = self.rect, layers * dx
        out = []
        if r.x1 - r.x0 < d * (1 - 1e-9):
            out += [("left", Rect(r.x0 - d, r.x0, r.z0, r.z1)), ("right", Rect(r.x1, r.x1 + d, r.z0, r.z1))]
        if r.z1 - r.z0 < d * (1 - 1e-9):
            out += [("bottom", Rect(r.x0, r.x1, r.z0 - d, r.z0)), ("top", Rect(r.x0, r.x1, r.z1, r.z1 + d))]
        return out

    def thin_plate(self, wall_layers: int) -> bool:
        return self.kind == "plate" and self.layers < wall_layers


def narrowest_width(geom, dx: float) -> float:
    """The width of the thinnest part of a shape, to dx/8 [m]: the least 2r such that the
    morphological opening by a square of half-side r (a mitred buffer in and out) loses area,
    searched from dx/8 up; inf for a shape with no part thinner than 64 dx.  A square keeps
    the convex corners of any angle the mitre holds, so only a part too thin for the square
    to pass is lost, not a sharp corner."""
    area = geom.area
    if area <= 0:
        return 0.0

    def loses(r):
        kept = geom.buffer(-r, join_style="mitre", mitre_limit=10.0).buffer(r, join_style="mitre", mitre_limit=10.0)
        return area - kept.intersection(geom).area > 1e-3 * (2 * r) * (2 * r) + 1e-9 * area

    step = 0.0625 * dx
    r = step
    while r <= 32.0 * dx:
        if loses(r):
            return 2.0 * (r - step) if r > step else 0.0
        r += step
    return math.inf


#: a circular arc of a wall's outline is drawn by chords whose sagitta (the largest distance
#: from the arc) is at most this fraction of the arc's radius
ARC_SAGITTA = 1e-4


def outline_points(points, arcs=None) -> list[tuple[float, float]]:
    """The vertices of a wall's outline: ``points`` with each edge named in ``arcs`` (entries
    [k, xc, zc, turn]: the edge from point k to point k + 1, cyclic, is the circular arc about
    (xc, zc), counter-clockwise for turn = +1, clockwise for -1) drawn by chords of sagitta
    ARC_SAGITTA r; the chords' vertices lie on the arc."""
    pts = [tuple(map(float, p)) for p in points]
    by_edge = {int(a[0]): (float(a[1]), float(a[2]), float(a[3])) for a in (arcs or [])}
    out = []
    n = len(pts)
    for k in range(n):
        out.append(pts[k])
        if k not in by_edge:
            continue
        xc, zc, turn = by_edge[k]
        (x0, z0), (x1, z1) = pts[k], pts[(k + 1) % n]
        r = pm.hypot(x0 - xc, z0 - zc)
        a0, a1 = pm.atan2(z0 - zc, x0 - xc), pm.atan2(z1 - zc, x1 - xc)
        sweep = (a1 - a0) % (2 * pm.PI) if turn > 0 else -((a0 - a1) % (2 * pm.PI))
        step = 2.0 * pm.acos(1.0 - ARC_SAGITTA)
        m = max(1, int(math.ceil(abs(sweep) / step)))
        for j in range(1, m):
            a = a0 + sweep * j / m
            out.append((xc + r * pm.cos(a), zc + r * pm.sin(a)))
    return out


#: the upstream quadrant of the WES standard crest with a vertical upstream face, three
#: circular arcs from the apex upstream, each tangent to the next: (radius, x where it ends),
#: both in units of the design head Hd, x from the apex (U.S. Army Corps of Engineers,
#: Hydraulic Design Criteria, sheets 111-2 to 111-2/1; EM 1110-2-1603).  The last ends, at
#: x = -0.2818 Hd and 0.136 Hd below the apex, tangent to the vertical face.
WES_UPSTREAM = ((0.50, -0.175), (0.20, -0.276), (0.04, -0.2818))
#: the downstream quadrant of the WES standard crest: x^n = K Hd^(n - 1) y, y below the apex
WES_EXPONENT, WES_K = 1.85, 2.0


def wes_crest_z(x, design_head):
    """Height of the WES crest's downstream quadrant below its apex at x >= 0 from it [m],
    y = x^1.85 / (2 Hd^0.85) (returned as -y, a height)."""
    x = np.asarray(x, dtype=float)
    return -pm.power(np.maximum(x, 0.0), WES_EXPONENT) / (WES_K * pm.power(design_head, WES_EXPONENT - 1.0))


def wes_upstream(hd: float):
    """The points where the upstream arcs meet (from the apex upstream) and their centres,
    relative to the apex [m]: each centre lies on the normal through the previous arc's end,
    so that each arc is tangent to the last."""
    ends, centres = [(0.0, 0.0)], []
    centre = (0.0, -WES_UPSTREAM[0][0] * hd)
    for k, (r, x_end) in enumerate(WES_UPSTREAM):
        r *= hd
        if k:
            (px, pz), (cx, cz) = ends[-1], centres[-1]
            r_prev = WES_UPSTREAM[k - 1][0] * hd
            centre = (px + (cx - px) * r / r_prev, pz + (cz - pz) * r / r_prev)
        centres.append(centre)
        x = x_end * hd
        ends.append((x, centre[1] + math.sqrt(max(r * r - (x - centre[0]) * (x - centre[0]), 0.0))))
    return ends, centres


def ogee_outline(crest, design_head: float, height: float, toe_radius: float):
    """Points and arcs ([k, xc, zc, turn], :func:`outline_points`) of a WES standard ogee
    crest with a vertical upstream face standing on a floor ``height`` below its apex at
    ``crest`` = (x, z): up the face to the upstream arcs (:data:`WES_UPSTREAM`), over the apex,
    down the downstream quadrant (:func:`wes_crest_z`, chords within ARC_SAGITTA Hd of the curve)
    to the point where a circular toe of radius ``toe_radius`` tangent to it meets the floor
    tangentially (none for 0: the curve runs to the floor), then back along the floor.

    Fresh lists on every call, from one computation per set of arguments: a scene's compile
    asks for its ogee's outline a dozen times (validation, the lattice's origin, the walls),
    and each takes about a second (the toe's bisection in weirsph.portable's scalar power)."""
    xc, zc = map(float, crest)
    points, arcs = _ogee_outline(xc, zc, float(design_head), float(height), float(toe_radius))
    return [list(p) for p in points], [list(a) for a in arcs]


@functools.lru_cache(maxsize=64)
def _ogee_outline(xc: float, zc: float, hd: float, P: float, rt: float):
    """:func:`ogee_outline` as tuples (immutable, so that the cache hands out no shared list)."""
    floor = -P
    n, K = WES_EXPONENT, WES_K

    def slope(x):  # -dz/dx of the downstream curve
        return n * pm.power(x, n - 1.0) / (K * pm.power(hd, n - 1.0))

    def gap(x):    # height of the curve above where a toe arc tangent to it at x would meet the floor
        th = pm.atan(slope(x))
        return float(wes_crest_z(x, hd)) - (floor + rt * (1.0 - pm.cos(th)))

    lo, hi = 0.0, hd
    while gap(hi) > 0:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gap(mid) > 0 else (lo, mid)
    x_t = 0.5 * (lo + hi)
    # the downstream curve by chords: a chord of length l on a curve of curvature k strays
    # l^2 k / 8 from it
    xs, x = [0.0], 0.0
    tol = ARC_SAGITTA * hd
    while x < x_t:
        xm = x + 1e-3 * hd
        s = slope(xm)
        kappa = (n - 1.0) * s / xm / ((1.0 + s * s) * math.sqrt(1.0 + s * s))
        step = min(0.05 * hd, math.sqrt(8.0 * tol / kappa)) / math.sqrt(1.0 + s * s)
        x = min(x + step, x_t)
        xs.append(x)
    down = [(xc + x, zc + float(wes_crest_z(x, hd))) for x in xs[1:]]
    ends, centres = wes_upstream(hd)
    face_x = xc + ends[-1][0]
    points = [(face_x, zc + floor)] + [(xc + x, zc + z) for x, z in reversed(ends)]
    arcs = []
    for k in range(len(centres)):  # up the face, then over the arcs towards the apex: clockwise
        arcs.append([len(points) - 2 - k, xc + centres[k][0], zc + centres[k][1], -1])
    arcs.sort()
    points += down
    if rt > 0:
        th = pm.atan(slope(x_t))
        cx = xc + x_t + rt * pm.sin(th)
        arcs.append([len(points) - 1, cx, zc + floor + rt, 1])
        points.append((cx, zc + floor))
    return tuple(tuple(p) for p in points), tuple(tuple(a) for a in arcs)


def wall_outline(w: dict):
    """(points, arcs) of a polygon or ogee wall's table."""
    if w.get("shape") == "ogee":
        return ogee_outline(w["crest"], w["design_head"], w["height"], w["toe_radius"])
    return w["points"], w.get("arcs")


class PolygonSolid(Solid):
    """A polygonal wall ``shape = "polygon"``, ``points = [[x, z], ...]`` (closed implicitly,
    either orientation), with circular arcs for the edges named in ``arcs``
    (:func:`outline_points`); shapely does its predicates, areas and distances.  Its dummies
    follow the boundary of the scene's solids (:func:`boundary_layers`)."""

    follows_boundary = True

    def __init__(self, kind: str, index: int, points, name: str | None = None, remove_at: float | None = None,
                 arcs=None):
        self.kind, self.index = kind, index
        self.points = outline_points(points, arcs)
        self.name, self.remove_at = name, remove_at
        self.polygon = shapely.Polygon(self.points)
        shapely.prepare(self.polygon)
        self.layers = None

    def __repr__(self) -> str:
        return f"PolygonSolid({self.label}, {len(self.points)} points)"

    def contains(self, x, z):
        x = np.asarray(x, dtype=float)
        return shapely.contains_xy(self.polygon, x, np.asarray(z, dtype=float))

    def bounds(self) -> Rect:
        x0, z0, x1, z1 = self.polygon.bounds
        return Rect(x0, x1, z0, z1)

    def shape(self):
        return self.polygon

    def containment_core(self, dx: float, origin: tuple[float, float]) -> None:
        """None: the region behind its dummies is that of the solids that follow their
        boundary together (:func:`boundary_core`)."""
        return None

    def outline(self) -> tuple[np.ndarray, np.ndarray]:
        """Its exterior ring: its dummies, off the lattice, do not draw its shape."""
        return self.polygon.exterior.xy

    def thickness(self) -> float:
        """The narrowest part's width [m] (:func:`narrowest_width` at a spacing of a hundredth
        of the polygon's smaller bounding size)."""
        b = self.bounds()
        return narrowest_width(self.polygon, 0.01 * min(b.x1 - b.x0, b.z1 - b.z0))

    def overlap_area(self, rect: Rect) -> float:
        return float(self.polygon.intersection(shapely.box(rect.x0, rect.z0, rect.x1, rect.z1)).area)

    def opening(self, other: Solid) -> float | None:
        """The least distance to the other solid, in any direction; None where they touch."""
        d = float(self.polygon.distance(solid_geometry(other)))
        return d if d > 0 else None

    def backing_strips(self, dx: float, layers: int) -> list[tuple[str, Rect]]:
        """None: a polygon's dummies come from the boundary of the scene's solids together
        (:func:`boundary_layers`), so a polygon on a bed or against a wall is covered by them."""
        return []


def solid_geometry(s: Solid):
    """A solid as a shapely geometry (:meth:`Solid.shape`)."""
    return s.shape()


def boundary_core(solids, dx: float):
    """The solids among ``solids`` whose dummies follow the boundary, together, shrunk by dx/2
    [m] (a mitred inward offset): the region behind their first dummy layer, where a water
    particle has leaked through them, as a prepared shapely geometry; None where there are
    none or nothing is left of them."""
    shapes = [s.shape() for s in solids if s.follows_boundary]
    if not shapes:
        return None
    core = shapely.union_all(shapes).buffer(-0.5 * dx, join_style="mitre", mitre_limit=10.0)
    if core.is_empty:
        return None
    shapely.prepare(core)
    return core


def solid_union(solids, extra: list[Rect] = ()):
    """The union of solids (and rectangles, such as a thin wall's backing strips) as one
    shapely geometry, with edges that lie within 1e-9 m of each other merged."""
    parts = [solid_geometry(s) for s in solids] + [shapely.box(r.x0, r.z0, r.x1, r.z1) for r in extra]
    if not parts:
        return shapely.Polygon()
    return shapely.union_all(parts, grid_size=1e-9)


#: a vertex of a dummy ring where its direction turns by more than this [degrees] is a corner:
#: a dummy sits on it, and the spacing is set between corners (a circular arc's many short
#: segments turn by less and are spaced as one curve)
CORNER_ANGLE = 15.0


def ring_points(ring, dx: float) -> np.ndarray:
    """Points along a closed ring (a shapely LinearRing) about dx apart [m], shape (n, 2): one
    on each corner (:data:`CORNER_ANGLE`) and, between two corners, the stretch divided into
    round(length/dx) equal parts (at least one); a ring without corners into round(L/dx) parts
    from its first vertex.  On a rectangle whose sides are whole multiples of dx these are the
    lattice's points."""
    xy = np.asarray(ring.coords, dtype=float)[:-1]     # a ring repeats its first vertex
    n = len(xy)
    if n < 2:
        return xy
    nxt = np.roll(xy, -1, axis=0) - xy
    prv = xy - np.roll(xy, 1, axis=0)
    ang = np.degrees(np.abs(pm.atan2(prv[:, 0] * nxt[:, 1] - prv[:, 1] * nxt[:, 0],
                                     prv[:, 0] * nxt[:, 0] + prv[:, 1] * nxt[:, 1])))
    corners = np.flatnonzero(ang > CORNER_ANGLE)
    closed = np.vstack([xy, xy[:1]])
    seg = pm.hypot(*np.diff(closed, axis=0).T)
    s_at = np.concatenate([[0.0], np.cumsum(seg)])       # arc length at each vertex
    total = s_at[-1]
    if total <= 0:
        return xy[:1]
    starts = [0.0] if corners.size == 0 else list(s_at[corners])
    out = []
    for k, a in enumerate(starts):
        b = (starts[k + 1] if k + 1 < len(starts) else starts[0] + total)
        m = max(1, int(round((b - a) / dx)))
        s = (a + (b - a) * np.arange(m) / m) % total
        out.append(np.column_stack([np.interp(s, s_at, closed[:, 0]), np.interp(s, s_at, closed[:, 1])]))
    return np.vstack(out)


def boundary_layers(geom, dx: float, layers: int) -> list[np.ndarray]:
    """Dummy layers that follow the boundary of a solid region: layer k (0 to layers - 1) on
    the curve (k + 1/2) dx inside it (a mitred inward offset, so a layer keeps the region's
    corners and, at a corner the water wraps round, turns as the lattice's layers do), points
    about dx apart along it (:func:`ring_points`).  Layer 0 lies dx/2 inside the boundary, where
    the first lattice row of a rectangular wall lies, so that water placed at least dx/2
    outside it starts one spacing from the first layer (METHOD §4).  Returns one (n, 2) array
    per layer."""
    out = []
    for k in range(layers):
        inner = geom.buffer(-(k + 0.5) * dx, join_style="mitre", mitre_limit=10.0)
        pts = []
        for poly in getattr(inner, "geoms", [inner]):
            if poly.is_empty or poly.geom_type != "Polygon":
                continue
            for ring in [poly.exterior, *poly.interiors]:
                pts.append(ring_points(ring, dx))
        out.append(np.vstack(pts) if pts else np.zeros((0, 2)))
    return out


def plate_rect(data: dict, plate: dict) -> Rect:
    """A plate is a wall of `layers` dummy layers whose upstream face is at x [m]."""
    dx = spacing(data)
    return Rect(plate["x"], plate["x"] + plate["layers"] * dx, *plate["z"])


def bevelled_plate_points(data: dict, plate: dict) -> list[list[float]]:
    """Outline of a plate with ``bevel`` [degrees]: its crest one spacing dx wide at the
    upstream face, the downstream face cut back from it at ``bevel`` from the vertical to the
    plate's full thickness (a laboratory weir plate's chamfer, which leaves the sharp upstream
    edge for the nappe to spring from)."""
    r = plate_rect(data, plate)
    dx = spacing(data)
    run = (r.x1 - r.x0) - dx
    drop = run / pm.tan(math.radians(plate["bevel"]))
    return [[r.x0, r.z0], [r.x0, r.z1], [r.x0 + dx, r.z1], [r.x1, r.z1 - drop], [r.x1, r.z0]]


def solids_of(data: dict, t: float | None = 0.0) -> list[Solid]:
    """The walls and then the plates of a validated scene table present at time t [s]
    (all of them when t is None)."""
    out: list[Solid] = []
    for k, w in enumerate(data["wall"]):
        if w.get("shape", "rectangle") in ("polygon", "ogee"):
            pts, arcs = wall_outline(w)
            out.append(PolygonSolid("wall", k, pts, w["name"], w["remove_at"], arcs))
        else:
            out.append(RectSolid("wall", k, Rect(*w["x"], *w["z"]), w["name"], w["remove_at"]))
    for k, p in enumerate(data["plate"]):
        if p.get("bevel") is not None:
            out.append(PolygonSolid("plate", k, bevelled_plate_points(data, p), p["name"], p["remove_at"]))
        else:
            out.append(RectSolid("plate", k, plate_rect(data, p), p["name"], p["remove_at"], p["layers"]))
    return out if t is None else [s for s in out if s.present(t)]


def lattice_axes(domain: Rect, dx: float, pad: int = 0,
                 origin: tuple[float, float] = (0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Cell centres (1-D, x and z) of the lattice over a domain, ``pad`` cells beyond it.

    Cell centres sit at (i + 1/2) dx from the lattice's origin (:func:`lattice_origin`: (0, 0)
    unless a structure needs another), so its lines are the origin's coordinates plus whole
    spacings; every edge falls on the nearest lattice line.  A centre depends only on its
    index i, so padding leaves the centres of the domain's cells as they are.  An origin of
    zero gives the bits of ``(i + 1/2) dx`` itself.
    """
    ox, oz = origin
    i0, i1 = math.floor((domain.x0 - ox) / dx + 1e-9) - pad, math.ceil((domain.x1 - ox) / dx - 1e-9) + pad
    k0, k1 = math.floor((domain.z0 - oz) / dx + 1e-9) - pad, math.ceil((domain.z1 - oz) / dx - 1e-9) + pad
    return ox + (np.arange(i0, i1) + 0.5) * dx, oz + (np.arange(k0, k1) + 0.5) * dx


@dataclass(frozen=True)
class StructureLine:
    """A line a structure is defined by: the crest of a weir, the lip of a gate, the top of a
    sill, a plate's upstream face.  The lattice puts an edge on the nearest lattice line, so a
    structure stands where it is drawn only where its lines are lattice lines."""

    axis: str        #: "x" (a vertical line) or "z" (a horizontal one)
    value: float     #: where the scene draws it [m]
    label: str       #: how messages name it: "the weir's crest (z = 0.3 m)"
    size: float      #: the structure's size [m]: a line within 1e-3 of it is honoured

    def shift(self, dx: float, origin: tuple[float, float]) -> float:
        """Where the lattice builds the line minus where it is drawn [m]."""
        return built_line(self.value, dx, origin[0 if self.axis == "x" else 1]) - self.value

    def honoured(self, dx: float, origin: tuple[float, float]) -> bool:
        return abs(self.shift(dx, origin)) <= STRUCTURE_TOLERANCE * self.size


#: a structure's line stands where drawn when the lattice builds it within this fraction of
#: the structure's size
STRUCTURE_TOLERANCE = 1e-3


def built_line(v: float, dx: float, origin: float = 0.0) -> float:
    """The lattice line nearest to v [m] on a lattice whose lines are origin + k dx: where an
    edge drawn at v is built (cells are solid where their centre is inside)."""
    return origin + round((v - origin) / dx) * dx


def structure_lines(data: dict) -> list[StructureLine]:
    """The lines that define the scene's structures, the most important first: the [weir]'s
    crest and crest edge, then each rectangular plate's top, lower edge (a gate's lip) and
    upstream face, then the top of each rectangular wall that stands inside the domain clear
    of its sides (a sill, a step, a broad crest; not the bed, not a channel's end wall); of the
    horizontal lines only those at or below the highest water at the start (a divider's top
    above the water shapes no flow, the water's level does).  None in a scene with a
    polygon wall or a bevelled plate: every dummy there follows the solids' outline, so
    every line stands where drawn (:func:`weirsph.compile.boundary_dummies`)."""
    if any(s.follows_boundary for s in solids_of(data, None)):
        return []
    dom = Rect(*data["domain"]["x"], *data["domain"]["z"])
    tol = 1e-9 * max(dom.x1 - dom.x0, dom.z1 - dom.z0)
    lines: list[StructureLine] = []

    def inside(v, lo, hi):
        return lo + tol < v < hi - tol

    weir = data.get("weir")
    if weir:
        crest, w = float(weir["bed"]) + float(weir["height"]), float(weir["height"])
        lines.append(StructureLine("z", crest, f"the weir's crest (z = {crest:g} m)", w))
        lines.append(StructureLine("x", float(weir["x"]), f"the weir's crest edge (x = {float(weir['x']):g} m)", w))
    solids = solids_of(data, None)
    water = water_top(data)

    def wet(z):  # at or below the highest water at the start: a line the water stands against
        return z <= water + tol

    def free(s, x, z):  # no solid that stays holds the point: the edge there meets water
        return not any(o is not s and o.remove_at is None and bool(o.contains(x, z)) for o in solids)

    # the plates' lines before the walls': a gate's lip or a weir plate's top before a sill's
    for s in sorted(solids, key=lambda o: o.kind != "plate"):
        if not isinstance(s, RectSolid):
            continue
        r = s.bounds()
        size = max(min(r.z1, dom.z1) - max(r.z0, dom.z0), min(r.x1, dom.x1) - max(r.x0, dom.x0))
        xm, eps = 0.5 * (r.x0 + r.x1), 1e-6 * size
        if s.kind == "plate":
            if inside(r.z1, dom.z0, dom.z1) and free(s, xm, r.z1 + eps) and wet(r.z1):
                lines.append(StructureLine("z", r.z1, f"the top of {s.label} (z = {r.z1:g} m)", size))
            if inside(r.z0, dom.z0, dom.z1) and free(s, xm, r.z0 - eps) and wet(r.z0):
                lines.append(StructureLine("z", r.z0, f"the lower edge of {s.label} (z = {r.z0:g} m)", size))
            if inside(r.x0, dom.x0, dom.x1):
                lines.append(StructureLine("x", r.x0, f"the upstream face of {s.label} (x = {r.x0:g} m)", size))
            continue
        if r.x0 <= dom.x0 + tol or r.x1 >= dom.x1 - tol:
            continue                                   # a bed or an end wall: at the domain's side
        if inside(r.z1, dom.z0, dom.z1) and wet(r.z1):
            lines.append(StructureLine("z", r.z1, f"the top of {s.label} (z = {r.z1:g} m)", size))
    return lines


def water_top(data: dict) -> float:
    """The highest water at the start [m]: the fluid blocks' tops and the inflow's level."""
    tops = []
    for b in data["fluid"]:
        if b.get("shape", "rectangle") == "polygon":
            tops.append(max(float(p[1]) for p in b["points"]))
        else:
            tops.append(float(b["z"][1]))
    inflow = data.get("inflow")
    if inflow:
        depth = inflow.get("depth")
        if isinstance(depth, (int, float)):
            tops.append(float(inflow["bed"]) + float(depth))
        elif isinstance(depth, list):        # a table [[t, depth], ...]: its highest
            tops.append(float(inflow["bed"]) + max(float(row[1]) for row in depth))
        else:                                # "measured": the level is the flow's to find
            return math.inf
    return max(tops) if tops else math.inf


def lattice_origin(data: dict, dx: float | None = None) -> tuple[float, float]:
    """The origin of the scene's lattice: on each axis, the first of
    :func:`structure_lines` (the weir's crest first) falls on a lattice line; (0, 0), on
    which an edge at x = 0 or z = 0 is a lattice line, where that line is one already (to
    one part in 1e9 of dx) or the scene has none.  Returned in [-dx/2, dx/2]."""
    if dx is None:
        dx = spacing(data)
    origin = [0.0, 0.0]
    for axis, k in (("x", 0), ("z", 1)):
        line = next((ln for ln in structure_lines(data) if ln.axis == axis), None)
        if line is None:
            continue
        off = line.value - round(line.value / dx) * dx
        if abs(off) > 1e-9 * dx:
            origin[k] = off
    return origin[0], origin[1]


def lattice_fit(data: dict, dx: float | None = None,
                origin: tuple[float, float] | None = None) -> list[tuple[StructureLine, float]]:
    """(line, shift [m]) of every structure line the lattice does not honour (shift beyond
    :data:`STRUCTURE_TOLERANCE` of its size): the scene's structure stands elsewhere.  The
    lattice is the scene's (:func:`lattice_origin`) unless ``origin`` names the one a run was
    built on."""
    if dx is None:
        dx = spacing(data)
    if origin is None:
        origin = lattice_origin(data, dx)
    return [(ln, ln.shift(dx, origin)) for ln in structure_lines(data) if not ln.honoured(dx, origin)]


def fitting_resolutions(data: dict, span: float = 1.0) -> tuple[float | None, float | None]:
    """The nearest resolutions below and above the scene's at which every structure line is
    honoured (within ``span`` of the resolution, relative; None where there is none)."""
    res = float(data["resolution"])
    dx = spacing(data)
    lines = structure_lines(data)
    candidates = set()
    for axis in ("x", "z"):
        on = [ln for ln in lines if ln.axis == axis]
        for ln in on[1:]:
            d = abs(ln.value - on[0].value)
            if d <= 0:
                continue
            for n in range(max(1, math.floor(d / (dx * (1 + span)))), math.ceil(d / (dx / (1 + span))) + 1):
                candidates.add(data["depth"] * n / d)
    below = above = None
    for r in sorted(candidates):
        if not res / (1 + span) <= r <= res * (1 + span) or abs(r - res) < 1e-9 * res:
            continue
        d2 = dict(data, resolution=r)
        if lattice_fit(d2):
            continue
        if r < res:
            below = r
        elif above is None:
            above = r
    return below, above


def dilate(mask: np.ndarray) -> np.ndarray:
    """One step of 8-neighbour (Chebyshev) dilation."""
    p = np.pad(mask, 1)
    out = np.zeros_like(mask)
    for di in (0, 1, 2):
        for dj in (0, 1, 2):
            out |= p[di : di + mask.shape[0], dj : dj + mask.shape[1]]
    return out


class FluidReach:
    """Where fluid may ever be: a callable (x, z) -> bool array.

    Outside the domain: never.  Inside: the lattice cells connected (8-neighbour) to a fluid
    block or to the inflow buffer through cells no standing solid holds; a sink that water
    reaches counts whole, but water does not cross it (it is removed there).  Solids that go
    later (gates) do not block.  The flood fill runs only when a point inside the domain is
    asked about.
    """

    def __init__(self, data: dict, dx: float, origin: tuple[float, float] | None = None):
        self.data, self.dx = data, dx
        #: the lattice's origin (default the scene's: :func:`lattice_origin`)
        self.origin = origin
        self.domain = Rect(*data["domain"]["x"], *data["domain"]["z"])
        self._mask = None

    def mask(self) -> np.ndarray:
        if self._mask is None:
            d, dx = self.data, self.dx
            xc, zc = lattice_axes(self.domain, dx,
                                  origin=self.origin if self.origin is not None else lattice_origin(d, dx))
            X, Z = np.meshgrid(xc, zc, indexing="ij")
            barrier = np.zeros(X.shape, dtype=bool)
            for s in solids_of(d, None):
                if s.remove_at is None:
                    barrier |= s.contains(X, Z)
            sinks = [Rect(*sk["x"], *sk["z"]).contains(X, Z) for sk in d["sink"]]
            sink = np.zeros(X.shape, dtype=bool)
            for sk in sinks:
                sink |= sk
            seed = np.zeros(X.shape, dtype=bool)
            for b in d["fluid"]:
                seed |= FluidShape(b).contains(X, Z)
            inflow = d.get("inflow")
            if inflow is not None:
                x0 = inflow["x"] - inflow["layers"] * dx
                seed |= (X > x0) & (X < inflow["x"]) & (Z > inflow["bed"])
            # a cell whose centre lies beyond the domain (the lattice's edge cells straddle it
            # where the domain's sides are not lattice lines) holds no water and passes none
            dom = self.domain
            passable = ~barrier & (X > dom.x0) & (X < dom.x1) & (Z > dom.z0) & (Z < dom.z1)
            reach = seed & passable
            while True:
                grown = dilate(reach & ~sink) & passable
                grown |= reach
                if np.array_equal(grown, reach):
                    break
                reach = grown
            for sk in sinks:            # water reaching a sink may be anywhere in it
                if (reach & sk).any():
                    reach |= sk & passable
            self._mask, self._axes = reach, (xc, zc)
        return self._mask

    def __call__(self, x, z):
        x, z = np.asarray(x, dtype=float), np.asarray(z, dtype=float)
        dom = self.domain
        out = (x > dom.x0) & (x < dom.x1) & (z > dom.z0) & (z < dom.z1)
        if out.any():
            mask = self.mask()
            xc, zc = self._axes
            i = np.clip(np.floor((x[out] - xc[0]) / self.dx + 0.5).astype(int), 0, len(xc) - 1)
            k = np.clip(np.floor((z[out] - zc[0]) / self.dx + 0.5).astype(int), 0, len(zc) - 1)
            out[out] = mask[i, k]
        return out


def backing(solids: list[Solid], dx: float, layers: int, fluid_may_be) -> tuple[list[Rect], list[tuple[Solid, str]]]:
    """Where the dummy layers of walls thinner than ``layers`` dx continue.

    For each wall (not plates) thinner than ``layers`` dx across some pair of faces, each
    face's strip of depth ``layers`` dx behind it is usable when no point of it is a place
    where fluid may be: each lies inside another of ``solids`` (thin plates excepted) or where
    ``fluid_may_be(x, z)`` (a :class:`FluidReach`) says no fluid comes.  Returns the usable
    strips, and (solid, axis) for each thin axis where neither strip is usable.
    """
    others = [s for s in solids if not s.thin_plate(layers)]
    strips, missing = [], []
    for s in solids:
        if s.kind != "wall":
            continue
        by_axis: dict[str, list[Rect]] = {}
        for face, strip in s.backing_strips(dx, layers):
            axis = "x" if face in ("left", "right") else "z"
            by_axis.setdefault(axis, [])
            x, z = strip.samples(0.25 * dx)
            free = np.ones(x.shape, dtype=bool)
            for o in others:
                if o is not s:
                    free &= ~o.contains(x, z)
            if free.any():
                free[free] = fluid_may_be(x[free], z[free])
            if not free.any():
                by_axis[axis].append(strip)
        for axis, usable in by_axis.items():
            if usable:
                strips += usable
            else:
                missing.append((s, axis))
    return strips, missing


class FluidShape:
    """A fluid block: a rectangle (x, z) or a polygon (points)."""

    def __init__(self, block: dict):
        self.block = block
        if block["shape"] == "rectangle":
            self.rect = Rect(*block["x"], *block["z"])
            self.top = block["z"][1]
        else:
            xs, zs = [p[0] for p in block["points"]], [p[1] for p in block["points"]]
            self.rect = Rect(min(xs), max(xs), min(zs), max(zs))
            self.top = max(zs)

    def bounds(self) -> Rect:
        return self.rect

    def contains(self, x, z):
        """Boolean array of the points (x, z) inside the block (same shape as x)."""
        if self.block["shape"] == "rectangle":
            return self.rect.contains(x, z)
        from matplotlib.path import Path as MPath  # point-in-polygon test

        path = MPath(np.asarray(self.block["points"], dtype=float))
        x = np.asarray(x)
        return path.contains_points(np.column_stack([x.ravel(), np.asarray(z).ravel()])).reshape(x.shape)

    def overlap_area(self, solid: Solid) -> float:
        """Area [m^2] shared with a solid (shapely's intersection)."""
        if self.block["shape"] == "rectangle" and not isinstance(solid, PolygonSolid):
            return solid.overlap_area(self.rect)
        r = self.rect
        geom = shapely.box(r.x0, r.z0, r.x1, r.z1) if self.block["shape"] == "rectangle" else \
            shapely.Polygon(self.block["points"])
        return float(geom.intersection(solid_geometry(solid)).area)
