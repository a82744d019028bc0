"""Scene validation: :func:`validate` checks a scene table against the schema, then the
geometry against itself and the resolution, and returns a :class:`Scene` with the defaults
filled in.

Every error is a :class:`~weirsph.scene.schema.SceneError` naming the key, the value and the
problem.  The geometric checks see walls and plates only through the
:class:`~weirsph.scene.geometry.Solid` interface.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass

import shapely

from .geometry import (FluidReach, FluidShape, Rect, Solid, spacing, wes_upstream, backing, outline_points, lattice_origin,
                       plate_rect, polygon_area, wall_outline,
                       solid_union, solids_of)
from .overrides import set_key
from .schema import (DOMAIN, EFFECTS, FIGURES, FLUID, INFLOW, INTEGRATORS, MAX_FRAMES, MAX_LATTICE_CELLS, MAX_MAGNITUDE,
                     MAX_SERIES_SAMPLES, OUTFLOW, PLATE, PROBE, RESERVED_SERIES, SINK, STABILITY, STEADY, TOP, WALL,
                     WEIR, SceneError, time_table, vector2, check_table, nappe_h0, required_c0, table_max, table_value)
from .toml import dumps_toml

__all__ = ["Scene", "validate"]


@dataclass
class Scene:
    """A validated scene: plain values with defaults filled in.

    ``data`` holds the whole table; attributes give the derived quantities.  Made by
    :func:`weirsph.load_scene` (or :func:`validate`), not changed afterwards: overrides make a
    new scene (:meth:`with_values`).  ``scene[key]`` reads a top-level key of ``data``.

    Attributes
    ----------
    data : dict
        The whole scene table, every default filled in.
    source : str
        TOML text of the scene as given (before overrides; for a table given to
        :func:`weirsph.load_scene`, the table written as TOML, overrides included).
    origin : str
        File path or built-in name ('<python>' for a table).
    derived : tuple of str
        Keys the scene left out whose defaults depend on other keys (``courant`` on the
        integrator): overrides re-derive them instead of keeping the old default.
    built_origin : tuple of float or None
        The lattice origin (x, z) [m] a run was built on, where it is not the one the scene
        gives today (a run file written before the origin followed the structures: (0, 0));
        set by :class:`weirsph.Result`, so that a run is measured on the lattice it ran on.

    Examples
    --------
    >>> import weirsph
    >>> scene = weirsph.load_scene("hydrostatic_tank")
    >>> scene.name, scene["depth"]
    ('hydrostatic_tank', 0.5)
    >>> finer = scene.with_values(resolution=60)
    """

    data: dict
    source: str = ""          #: TOML text of the scene as given (before overrides)
    origin: str = "<python>"  #: file path or built-in name
    #: keys the scene left out whose defaults depend on other keys (courant on the
    #: integrator): overrides re-derive them instead of keeping the old default
    derived: tuple = ()
    #: the lattice origin a run was built on, where it is not the one the scene gives today
    #: (a run file written before the origin followed the structures: (0, 0)); set by
    #: :class:`weirsph.Result`, so that a run is measured on the lattice it ran on
    built_origin: tuple | None = None

    # derived
    @property
    def name(self) -> str:
        """The scene's ``name``.

        Returns
        -------
        str
            The name.
        """
        return self.data["name"]

    @property
    def dx(self) -> float:
        """Particle spacing = smoothing length d [m]: depth / resolution.

        Returns
        -------
        float
            dx [m].
        """
        return spacing(self.data)

    @property
    def lattice_origin(self) -> tuple[float, float]:
        """(x, z) [m] of the lattice's origin.

        The lattice's lines are these plus whole spacings, chosen so that the weir's crest
        (or the first structure's line) is one (:func:`weirsph.scene.geometry.lattice_origin`);
        :attr:`built_origin` where it is set.

        Returns
        -------
        tuple of float
            (x, z) [m].
        """
        if self.built_origin is not None:
            return (float(self.built_origin[0]), float(self.built_origin[1]))
        return lattice_origin(self.data, self.dx)

    @property
    def effects(self) -> dict:
        """The scene's ``[effects]`` table (the switches of the physics' terms).

        Returns
        -------
        dict
            Effect name -> its value.
        """
        return self.data["effects"]

    def __getitem__(self, key):
        """Read a top-level key of :attr:`data`: ``scene["t_end"]``.

        Parameters
        ----------
        key : str
            The key.

        Returns
        -------
        object
            Its value (a table for ``domain``, ``effects``, ...).
        """
        return self.data[key]

    def with_values(self, **values) -> "Scene":
        """A copy with top-level or effect keys replaced (e.g. resolution=30), re-validated.

        Parameters
        ----------
        **values
            Keys to set, as :func:`weirsph.load_scene` takes them: a top-level key, a bare
            effect name, or a dotted path (``**{"fluid[0].velocity": [0.1, 0.0]}``).  The
            defaults that depend on other keys (:attr:`derived`) are derived again.

        Returns
        -------
        Scene
            The new scene, with this one's ``source`` and ``origin``; this one is not changed.

        Raises
        ------
        SceneError
            If a key is unknown or the new scene does not validate.
        """
        data = copy.deepcopy(self.data)
        for k in self.derived:
            data[k] = None
        for k, v in values.items():
            set_key(data, k, v)
        return validate(data, source=self.source, origin=self.origin)

    def to_toml(self) -> str:
        """Write the resolved scene (``data``, every default filled in) as TOML text.

        Returns
        -------
        str
            The TOML text.
        """
        return dumps_toml(self.data)

    def solids(self, t: float | None = 0.0) -> list[Solid]:
        """Give the walls and plates present at time t.

        Parameters
        ----------
        t : float or None, default 0.0
            Time [s]; None for every wall and plate, whether or not a gate removes it.

        Returns
        -------
        list of Solid
            The walls and plates as :class:`~weirsph.scene.geometry.Solid` objects.
        """
        return solids_of(self.data, t)

    def removal_times(self) -> list[float]:
        """List the times > 0 at which a removable wall part (gate) disappears.

        Returns
        -------
        list of float
            The ``remove_at`` times [s] of the walls and plates, sorted, each once.
        """
        ts = {w["remove_at"] for key in ("wall", "plate") for w in self.data[key]}
        return sorted(t for t in ts if t is not None and t > 0)



def _check_courant(top: dict) -> None:
    """Fill in the integrator's default Courant number and refuse one beyond its limit."""
    integ = INTEGRATORS[top["integrator"]]
    if top["courant"] is None:
        top["courant"] = integ.courant
        return
    v = top["courant"]
    if not 0 < v <= integ.courant_max:
        raise SceneError(
            f"key 'courant' = {v!r}: must lie in (0, {integ.courant_max:g}] with integrator "
            f"'{top['integrator']}'; {integ.note}"
        )



def _check_geometry(data: dict) -> None:
    dx = spacing(data)
    dom = Rect(*data["domain"]["x"], *data["domain"]["z"])
    tol = 1e-9 * max(dom.x1 - dom.x0, dom.z1 - dom.z0)
    layers = data["wall_layers"]
    solids = solids_of(data, None)
    for s in solids:
        r = s.bounds()
        if s.kind == "wall":
            # a solid whose dummies follow the boundary: its thin parts are found with the
            # others' (_check_thin_parts)
            size = s.thickness() if not s.follows_boundary else math.inf
            if size < dx * (1 - 1e-9):
                raise SceneError(
                    f"{s.label}: thickness {size:g} m is smaller than the particle spacing dx = {dx:g} m; "
                    f"refine the resolution (depth/resolution) or thicken the wall"
                )
            if not r.inside(dom, tol):
                w = data["wall"][s.index]
                where = {"polygon": f"points {w['points']}", "rectangle": f"x = {w['x']}, z = {w['z']}"}.get(
                    w["shape"], f"the ogee (crest {w['crest']}, bounds x = [{r.x0:.4g}, {r.x1:.4g}], "
                                f"z = [{r.z0:.4g}, {r.z1:.4g}])")
                raise SceneError(f"{s.label}: {where} extends outside the domain {data['domain']}")
        else:
            if r.z1 - r.z0 < dx * (1 - 1e-9):
                raise SceneError(f"{s.label}: height {r.z1 - r.z0:g} m is smaller than the particle spacing dx = {dx:g} m")
            if not r.inside(dom, tol):
                raise SceneError(
                    f"{s.label}: x = [{r.x0:g}, {r.x1:g}], z = {data['plate'][s.index]['z']} extends outside the "
                    f"domain {data['domain']}"
                )
    _check_thin_parts(data, dx)
    _check_openings(data, dx)
    if not data["fluid"]:
        raise SceneError("key 'fluid': a scene needs at least one fluid block")
    _check_polygons(data)
    _check_backing(data, dx)
    gnorm = math.hypot(*data["gravity"])
    blocks = []
    for k, b in enumerate(data["fluid"]):
        label = f"fluid[{k}]" + (f" ('{b['name']}')" if b["name"] else "")
        shape = FluidShape(b)
        r = shape.bounds()
        size = min(r.x1 - r.x0, r.z1 - r.z0)
        if size < dx * (1 - 1e-9):
            raise SceneError(
                f"{label}: size {size:g} m is smaller than the particle spacing dx = {dx:g} m "
                f"(depth/resolution = {data['depth']}/{data['resolution']})"
            )
        if not r.inside(dom, tol):
            raise SceneError(f"{label}: extends outside the domain x = {data['domain']['x']}, z = {data['domain']['z']}")
        for s in solids:
            a = shape.overlap_area(s)
            if a > (0.01 * dx) * (0.01 * dx):
                raise SceneError(f"{label} overlaps {s.label} (overlap area {a:.3g} m^2): fluid may not start inside a wall")
        for ol, orr in blocks:
            if r.overlap_area(orr) > (0.01 * dx) * (0.01 * dx) and b["shape"] == "rectangle":
                raise SceneError(f"{label} overlaps {ol}: fluid blocks must not overlap")
        if b["pressure"] == "hydrostatic" and gnorm > 0 and b["surface"] is not None and b["surface"] < r.z0:
            raise SceneError(f"{label}: surface = {b['surface']} lies below the block's bottom z = {r.z0}")
        blocks.append((label, r))
    for f in data["figures"]:
        if f not in FIGURES:
            raise SceneError(f"key 'figures': unknown figure {f!r}; known: {', '.join(FIGURES)}")
    model = data["effects"]["turbulence"]
    for needs, key in (("mixing_length", "mixing_length"), ("constant", "eddy_viscosity")):
        if model == needs and data[key] is None:
            raise SceneError(f"key 'effects.turbulence' = {model!r} needs the key '{key}' [m{'' if key == 'mixing_length' else '^2/s'}]")
    if int(data["turbulence_interval"]) > 1 and (model == "none" or data["turbulence_update"] != "step"):
        raise SceneError(f"key 'turbulence_interval' = {data['turbulence_interval']!r} holds a closure's accelerations "
                         f"over steps: it needs an effects.turbulence (it is {model!r}) and turbulence_update = "
                         f"\"step\" (it is {data['turbulence_update']!r})")
    ks = float(data["wall_roughness"])
    if ks > 0:
        if model == "none":
            raise SceneError(f"key 'wall_roughness' = {ks!r} needs an eddy viscosity to carry the bed shear into the "
                             f"water: set [effects] turbulence (\"mixing_length\", \"sps\" or \"constant\")")
        if float(data["von_karman"]) <= 0:
            raise SceneError(f"key 'wall_roughness' = {ks!r} needs von_karman > 0 (it is {data['von_karman']!r})")
        dx_scene = float(data["depth"]) / float(data["resolution"])
        if ks > 5 * dx_scene:
            raise SceneError(f"key 'wall_roughness' = {ks!r} m is more than 5 dx (dx = {dx_scene:.4g} m): the first "
                             f"layer of water, at dx/2 from the wall, would lie below the log law's origin ks/30 "
                             f"times e; refine the resolution or give a smaller ks")
    if isinstance(data["c0"], str) and data["c0"] != "auto":
        raise SceneError(f"key 'c0' = {data['c0']!r}: must be a number [m/s] or \"auto\"")
    if data["c0"] == "auto" and gnorm == 0:
        raise SceneError(
            f"keys 'gravity' = {data['gravity']!r} and 'c0' = \"auto\": c0 = \"auto\" scales the sound speed with "
            f"sqrt(2 |g| H_ref) and needs a gravity other than [0, 0]; give 'c0' [m/s] or a non-zero 'gravity'"
        )
    if data["c0"] == "auto" and not required_c0(data) <= MAX_MAGNITUDE:
        raise SceneError(
            f"key 'c0' = \"auto\" gives c0 = {required_c0(data):.4g} m/s (10 max(|u|max, sqrt(2 g H_ref)), |u|max "
            f"from the fluid velocities and the inflow's velocity or q/H), beyond {MAX_MAGNITUDE:g}; check those keys "
            f"(an inflow depth near 0 with a discharge)"
        )
    if not isinstance(data["c0"], str):
        c_min = required_c0(data)
        if data["c0"] < c_min * (1 - 1e-9):
            raise SceneError(
                f"key 'c0' = {data['c0']}: below the weak-compressibility limit {c_min:.4g} m/s "
                f"(10 max(|u|max, sqrt(2 g H_ref))); density would vary by more than 1 %"
            )


def _polygon_points_ok(b: dict) -> bool:
    pts = b["points"]
    return not (pts is None or b["x"] is not None or b["z"] is not None or not isinstance(pts, list)
                or len(pts) < 3 or any(vector2(p) if isinstance(p, list) else True for p in pts))


def _check_wall_shapes(data: dict) -> None:
    """Each wall has the keys of its shape; a polygon is simple (its edges cross nowhere, no
    edge doubles back) and encloses area; no plate thinner than ``wall_layers`` columns stands
    in a scene with polygon walls (a thin plate's face dummies are laid on the lattice)."""
    polygons = False
    for k, w in enumerate(data["wall"]):
        label = f"wall[{k}]" + (f" ('{w['name']}')" if w["name"] else "")
        ogee_keys = [key for key in OGEE_KEYS if w[key] is not None]
        if w["shape"] == "rectangle":
            if w["x"] is None or w["z"] is None or w["points"] is not None or w["arcs"] is not None or ogee_keys:
                raise SceneError(f"{label}: a rectangle needs 'x' and 'z' (and no 'points', 'arcs' or "
                                 f"{', '.join(repr(k) for k in ogee_keys) or 'ogee keys'})")
            continue
        polygons = True
        if w["shape"] == "ogee":
            _check_ogee(label, w)
            pts, arcs = wall_outline(w)
        else:
            stray = [repr(k) for k in ("x", "z") if w[k] is not None] + [repr(k) for k in ogee_keys]
            if stray:
                raise SceneError(f"{label}: a polygon wall is drawn by its 'points' (and 'arcs') alone: remove "
                                 f"{', '.join(stray)}")
            if not _polygon_points_ok(w):
                raise SceneError(f"{label}: a polygon needs 'points' = [[x, z], ...] with at least 3 points")
            pts, arcs = w["points"], w["arcs"]
            _check_arcs(label, pts, arcs)
        outline = outline_points(pts, arcs)
        if abs(polygon_area(outline)) <= 0:
            raise SceneError(f"{label}: polygon points {pts} enclose no area")
        why = shapely.is_valid_reason(shapely.Polygon(outline))
        if why != "Valid Geometry":
            raise SceneError(f"{label}: the polygon is not simple ({why}): its edges must not cross or touch")
    layers = data["wall_layers"]
    for k, p in enumerate(data["plate"]):
        if p["bevel"] is None:
            continue
        polygons = True
        if p["layers"] < max(layers, 2):
            raise SceneError(
                f"plate[{k}]" + (f" ('{p['name']}')" if p["name"] else "") +
                f": a bevelled plate needs layers >= wall_layers = {layers} (its dummies follow its outline, "
                f"inside it), got layers = {p['layers']}")
        # the cut drops run / tan(bevel) from the crest; it must end above the plate's foot
        # (compared without the division, which a bevel of a few ulp would make overflow)
        r = plate_rect(data, p)
        run = (r.x1 - r.x0) - spacing(data)
        height = r.z1 - r.z0
        b = math.radians(p["bevel"])
        if run * math.cos(b) >= height * math.sin(b):
            raise SceneError(
                f"plate[{k}]" + (f" ('{p['name']}')" if p["name"] else "") +
                f": bevel = {p['bevel']!r} degrees would cut the downstream face below the plate's foot (a cut "
                f"{run:.4g} m deep across a plate {height:.4g} m tall); it must exceed "
                f"{math.degrees(math.atan2(run, height)):.4g} degrees for this plate")
    if polygons:
        for k, p in enumerate(data["plate"]):
            if p["layers"] is not None and p["layers"] < layers:
                raise SceneError(
                    f"plate[{k}]" + (f" ('{p['name']}')" if p["name"] else "") +
                    f": layers = {p['layers']} is thinner than wall_layers = {layers}, which a scene with polygon walls "
                    f"does not support (a thin plate's dummies are laid on the lattice); make the plate a polygon wall "
                    f"or give it {layers} layers")


#: the keys of an ogee wall (scene.geometry.ogee_outline)
OGEE_KEYS = ("crest", "design_head", "height", "toe_radius")


def _check_ogee(label: str, w: dict) -> None:
    """An ogee wall has its apex, design head and height (and no rectangle or polygon keys);
    it stands higher than its upstream quadrant drops (0.136 Hd), so that the vertical face
    below it exists; the toe radius defaults to half the design head."""
    missing = [k for k in ("crest", "design_head", "height") if w[k] is None]
    extra = [k for k in ("x", "z", "points", "arcs") if w[k] is not None]
    if missing or extra:
        raise SceneError(f"{label}: an ogee needs 'crest' = [x, z], 'design_head' and 'height' (and no 'x', 'z', "
                         f"'points' or 'arcs'); " + (f"missing {', '.join(repr(k) for k in missing)}" if missing else
                                                     f"remove {', '.join(repr(k) for k in extra)}"))
    if w["toe_radius"] is None:
        w["toe_radius"] = 0.5 * w["design_head"]
    drop = -wes_upstream(w["design_head"])[0][-1][1]
    if not w["height"] > drop:
        raise SceneError(f"{label}: height = {w['height']!r} m is not above the crest's upstream quadrant, which "
                         f"drops {drop:.4g} m (0.136 design_head) to the vertical face")


def _check_arcs(label: str, pts: list, arcs) -> None:
    """Each arc [k, xc, zc, turn] names an edge (k a whole number, 0 <= k < len(points)) once,
    turns +1 or -1, and has both ends of its edge on one circle about (xc, zc) (to 1e-6 of the
    radius)."""
    if arcs is None:
        return
    seen = set()
    for a in arcs:
        if not (isinstance(a, list) and len(a) == 4 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                             for v in a)):
            raise SceneError(f"{label}: key 'arcs': each entry is [k, xc, zc, turn] (got {a!r})")
        k, xc, zc, turn = a
        if k != int(k) or not 0 <= k < len(pts) or int(k) in seen:
            raise SceneError(f"{label}: key 'arcs': entry {a!r} names edge {k!r}; an edge is a whole number from 0 to "
                             f"{len(pts) - 1} (from point k to the next), named once")
        seen.add(int(k))
        if turn not in (1, -1):
            raise SceneError(f"{label}: key 'arcs': entry {a!r}: turn must be +1 (counter-clockwise) or -1 (clockwise)")
        (x0, z0), (x1, z1) = pts[int(k)], pts[(int(k) + 1) % len(pts)]
        r0, r1 = math.hypot(x0 - xc, z0 - zc), math.hypot(x1 - xc, z1 - zc)
        if not r0 > 0 or abs(r1 - r0) > 1e-6 * r0:
            raise SceneError(f"{label}: key 'arcs': entry {a!r}: the edge's ends {pts[int(k)]} and "
                             f"{pts[(int(k) + 1) % len(pts)]} lie {r0:.6g} m and {r1:.6g} m from the centre, not on "
                             f"one circle")


def _check_thin_parts(data: dict, dx: float) -> None:
    """No part of the solids, taken together, is thinner than dx where a polygon wall is: a
    polygon's sharp toe on a bed is no feature, but a spike or a slab thinner than a spacing is
    (no lattice row fits in it, and its dummy layers would not cover the kernel support).  The
    parts the opening by a square of side dx (a mitred buffer in and out) removes are the thin
    ones; each is reported with the polygon it lies in."""
    if not any(s.follows_boundary for s in solids_of(data, None)):
        return
    r = 0.5 * dx * (1 - 1e-6)
    for t in _removal_instants(data):
        solids = solids_of(data, t)
        geom = solid_union(solids)
        kept = geom.buffer(-r, join_style="mitre", mitre_limit=10.0).buffer(r, join_style="mitre", mitre_limit=10.0)
        lost = geom.difference(kept)
        for part in getattr(lost, "geoms", [lost]):
            if part.is_empty or part.area <= 0.02 * dx * dx:
                continue
            for s in solids:
                if s.follows_boundary and s.shape().intersection(part).area > 0.01 * dx * dx:
                    c = part.representative_point()
                    raise SceneError(
                        f"{s.label}: a part of it near x = {c.x:.4g} m, z = {c.y:.4g} m "
                        f"is thinner than the particle spacing dx = {dx:g} m (area {part.area:.3g} m^2 that a square of "
                        f"side dx cannot reach){f' after t = {t:g} s' if t > 0 else ''}; refine the resolution "
                        f"(depth/resolution) or thicken it")


def _check_polygons(data: dict) -> None:
    """Each fluid block has the keys of its shape."""
    for k, b in enumerate(data["fluid"]):
        label = f"fluid[{k}]" + (f" ('{b['name']}')" if b["name"] else "")
        if b["shape"] == "rectangle":
            if b["x"] is None or b["z"] is None or b["points"] is not None:
                raise SceneError(f"{label}: a rectangle needs 'x' and 'z' (and no 'points')")
        else:
            pts = b["points"]
            stray = [k for k in ("x", "z") if b[k] is not None]
            if stray:
                raise SceneError(f"{label}: a polygon block is drawn by its 'points' alone: remove "
                                 f"{' and '.join(repr(k) for k in stray)} (a rectangle's keys)")
            if pts is None or len(pts) < 3 or any(vector2(p) if isinstance(p, list) else True for p in pts):
                raise SceneError(f"{label}: a polygon needs 'points' = [[x, z], ...] with at least 3 points")
            if abs(polygon_area(pts)) <= 0:
                raise SceneError(f"{label}: polygon points {pts} enclose no area")
            why = shapely.is_valid_reason(shapely.Polygon(pts))
            if why != "Valid Geometry":
                raise SceneError(f"{label}: the polygon is not simple ({why}): its edges must not cross or touch")


def _check_backing(data: dict, dx: float) -> None:
    """A wall thinner than ``wall_layers`` dx needs room for the rest of its dummy layers
    behind one face of each thin pair: outside the domain, in other walls, or where no fluid
    comes (:func:`~weirsph.scene.geometry.backing`), at every instant a gate goes."""
    layers = data["wall_layers"]
    if all(s.kind != "wall" or not s.backing_strips(dx, layers) for s in solids_of(data, None)):
        return
    reach = FluidReach(data, dx)
    for t in _removal_instants(data):
        _, missing = backing(solids_of(data, t), dx, layers, reach)
        for s, axis in missing:
            r = s.bounds()
            size = r.x1 - r.x0 if axis == "x" else r.z1 - r.z0
            raise SceneError(
                f"{s.label}: thickness {size:g} m (in {axis}) is smaller than {layers} dummy layers of dx = {dx:g} m "
                f"(= {layers * dx:g} m, needed to cover the kernel support) and fluid can reach both sides of it"
                f"{f' after t = {t:g} s' if t > 0 else ''}, so the rest of its layers has nowhere to go; refine "
                f"the resolution (depth/resolution), thicken the wall or make it a [[plate]]"
            )


def _removal_instants(data: dict) -> list[float]:
    """t = 0 and every time a solid goes: the configurations of solids a scene passes through."""
    return sorted({0.0} | {s.remove_at for s in solids_of(data, None) if s.remove_at is not None})


def _check_openings(data: dict, dx: float) -> None:
    """An opening between two solids that stand at the same time (a gate opening between
    two plates, a slot between walls) must hold at least one lattice row or column."""
    for t in _removal_instants(data):
        solids = solids_of(data, t)
        for i, a in enumerate(solids):
            for b in solids[i + 1 :]:
                gap = a.opening(b)
                if gap is not None and 0 < gap < dx * (1 - 1e-9):
                    raise SceneError(
                        f"{a.label} and {b.label}: the opening between them ({gap:g} m{f' after t = {t:g} s' if t > 0 else ''}) "
                        f"is smaller than the particle spacing dx = {dx:g} m; refine the resolution (depth/resolution)"
                    )


def _x_extent(b: dict) -> tuple[float, float]:
    """[x_min, x_max] of a fluid block; (inf, -inf) where its shape keys are not yet known
    to be right (:func:`_check_polygons` reports those)."""
    if b["shape"] == "rectangle" and b["x"] is not None:
        return b["x"][0], b["x"][1]
    pts = b["points"]
    if b["shape"] == "polygon" and isinstance(pts, list) and pts and not any(
            vector2(p) if isinstance(p, list) else True for p in pts):
        return min(p[0] for p in pts), max(p[0] for p in pts)
    return math.inf, -math.inf


#: the kernel support kappa d in units of dx (core.KAPPA): the least gap between the
#: thresholds of an inflow and an outflow, so that no buffer particle sees the other buffer
KERNEL_SUPPORT = 3


#: the range, in units of the set tailwater depth, within which a tailwater that holds a jump
#: moves its level (effects/tailwater.py)
HOLD_RANGE = (0.8, 1.2)


def _check_tailwater(top: dict, outflow: dict, dx: float, x1: float) -> None:
    """A tailwater outflow (``outflow.depth``) needs its ``bed``; its buffer (x_out to x1,
    bed to bed + the largest depth) must lie in the domain, clear of every solid, and hold
    at least one lattice row."""
    depth, bed = outflow["depth"], outflow["bed"]
    if depth is None:
        if outflow["absorbing"]:
            raise SceneError("key 'outflow.absorbing': only a tailwater outflow absorbs; give 'outflow.depth' "
                             "and 'outflow.bed' or remove 'outflow.absorbing'")
        if outflow["hold_jump_at"] is not None:
            raise SceneError("key 'outflow.hold_jump_at': only a tailwater outflow holds a jump; give 'outflow.depth' "
                             "and 'outflow.bed' or remove 'outflow.hold_jump_at'")
        if bed is not None:
            raise SceneError(f"key 'outflow.bed' = {bed!r}: only a tailwater outflow has a bed; give 'outflow.depth' "
                             f"(the depth it holds [m]) or remove 'outflow.bed'")
        return
    if bed is None:
        raise SceneError("outflow: 'outflow.depth' needs 'outflow.bed', the bed elevation under the tailwater [m]")
    hold = outflow["hold_jump_at"]
    top_z = bed + table_max(depth) * (HOLD_RANGE[1] if hold is not None else 1.0)
    if hold is not None:
        inflow = top["inflow"]
        if inflow is None or not isinstance(inflow["depth"], (int, float)):
            raise SceneError("key 'outflow.hold_jump_at': a jump is held against a supercritical inflow of set depth; "
                             "give 'inflow.depth' as a number [m]")
        if not inflow["x"] < hold < outflow["x"]:
            raise SceneError(f"key 'outflow.hold_jump_at' = {hold!r}: the jump is held between the inflow "
                             f"(x = {inflow['x']:g} m) and the outflow (x = {outflow['x']:g} m)")
    z0, z1 = top["domain"]["z"]
    if not (z0 <= bed and top_z <= z1):
        raise SceneError(f"keys 'outflow.bed' = {bed!r}, 'outflow.depth': the tailwater z = [{bed:g}, {top_z:g}] m "
                         f"lies outside the domain z = {top['domain']['z']}")
    low = table_value(depth, 0.0) if isinstance(depth, (int, float)) else min(row[1] for row in depth)
    if low < 0.5 * dx * (1 + 1e-9):
        raise SceneError(f"key 'outflow.depth': the tailwater must be at least dx/2 = {0.5 * dx:g} m deep to hold "
                         f"a row of particles (it falls to {low:g} m)")
    buf = Rect(outflow["x"], x1, bed, top_z)
    for sol in solids_of(top, None):
        a = sol.overlap_area(buf)
        if a > (0.01 * dx) * (0.01 * dx):
            raise SceneError(f"outflow: the tailwater buffer x = [{outflow['x']:g}, {x1:g}] m, z = [{bed:g}, {top_z:g}] m "
                             f"overlaps {sol.label} (overlap area {a:.3g} m^2): water may not stand inside a wall")


def _check_buffer_order(inflow: dict, outflow: dict, dx: float) -> None:
    """The flow runs in +x from the inflow buffer (``layers`` dx upstream of inflow.x) to the
    outflow buffer (``layers`` dx downstream of outflow.x): the outflow lies downstream of the
    inflow, the two buffers apart by at least the kernel support."""
    x_in, x_out = inflow["x"], outflow["x"]
    both = f"'inflow.x' = {x_in} and 'outflow.x' = {x_out}"
    if x_out <= x_in:
        a0, b1 = x_in - inflow["layers"] * dx, x_out + outflow["layers"] * dx
        overlap = " and the buffers overlap" if x_out < x_in and b1 > a0 else ""
        raise SceneError(
            f"keys {both}: the outflow must lie downstream of the inflow (outflow.x > inflow.x; the flow runs "
            f"in +x from the inflow buffer x = [{a0:g}, {x_in:g}] m to the outflow buffer "
            f"x = [{x_out:g}, {b1:g}] m){overlap}"
        )
    if x_out - x_in < KERNEL_SUPPORT * dx * (1 - 1e-9):
        raise SceneError(
            f"keys {both}: the thresholds are {x_out - x_in:g} m apart, less than the kernel support "
            f"{KERNEL_SUPPORT} dx = {KERNEL_SUPPORT * dx:g} m, so the two buffers would interact; move them apart "
            f"or refine the resolution (depth/resolution)"
        )


def _check_open_boundaries(top: dict) -> None:
    dx = spacing(top)
    dom = Rect(*top["domain"]["x"], *top["domain"]["z"])
    inflow = top["inflow"]
    if inflow is not None:
        if inflow["profile"] == "log_law" and not float(top["wall_roughness"]) > 0:
            raise SceneError("key 'inflow.profile' = \"log_law\" needs the scene's 'wall_roughness' ks > 0 [m], "
                             "the roughness of the log law's ln(30 y/ks)")
        has_q, has_u = inflow["discharge"] is not None, inflow["velocity"] is not None
        if has_q == has_u:
            raise SceneError("inflow: give exactly one of 'discharge' (q [m^2/s]) or 'velocity' (U [m/s])")
        d = inflow["depth"]
        if isinstance(d, str):
            if d != "measured":
                raise SceneError(f"key 'inflow.depth' = {d!r}: must be a number [m], a table [[t, H], ...] or \"measured\"")
            if not has_q:
                raise SceneError("inflow.depth = \"measured\" needs a 'discharge' (the level follows, the discharge is imposed)")
        else:
            msg = time_table(d)
            if msg:
                raise SceneError(f"key 'inflow.depth' = {d!r}: {msg}")
            if table_max(d) <= 0 or (isinstance(d, list) and min(r[1] for r in d) < 0):
                raise SceneError(f"key 'inflow.depth' = {d!r}: depths must be >= 0 and not all zero")
            if inflow["bed"] + table_max(d) > dom.z1:
                raise SceneError(
                    f"key 'inflow.depth' = {d!r}: the inflow (bed {inflow['bed']} m + depth {table_max(d)} m) "
                    f"is deeper than the domain (top z = {dom.z1} m)"
                )
        x0 = inflow["x"] - inflow["layers"] * dx
        if not (dom.x0 <= x0 and inflow["x"] <= dom.x1):
            raise SceneError(f"inflow: the buffer x = [{x0:g}, {inflow['x']:g}] m lies outside the domain x = {top['domain']['x']}")
        for k, b in enumerate(top["fluid"]):
            bx0 = _x_extent(b)[0]
            if bx0 < inflow["x"] - 1e-12:
                raise SceneError(
                    f"key 'inflow.x' = {inflow['x']}: fluid[{k}] starts at x = {bx0}, upstream of the inflow "
                    f"threshold (inside the inflow buffer x = [{x0:g}, {inflow['x']:g}] m, where fluid is deleted); "
                    f"start the fluid at or downstream of inflow.x"
                )
    outflow = top["outflow"]
    if outflow is not None:
        x1 = outflow["x"] + outflow["layers"] * dx
        if not (dom.x0 <= outflow["x"] and x1 <= dom.x1):
            raise SceneError(f"outflow: the buffer x = [{outflow['x']:g}, {x1:g}] m lies outside the domain x = {top['domain']['x']}")
        if inflow is not None:
            _check_buffer_order(inflow, outflow, dx)
        _check_tailwater(top, outflow, dx, x1)
        for k, b in enumerate(top["fluid"]):
            bx1 = _x_extent(b)[1]
            if bx1 > outflow["x"] + 1e-12:
                raise SceneError(
                    f"key 'outflow.x' = {outflow['x']}: the outflow threshold lies inside the fluid "
                    f"(fluid[{k}] reaches x = {bx1}); place it downstream of the initial fluid"
                )
    weir = top["weir"]
    if weir is not None:
        if weir["height"] < dx * (1 - 1e-9):
            raise SceneError(f"key 'weir.height' = {weir['height']!r}: smaller than the particle spacing dx = {dx:g} m "
                             f"(depth/resolution = {top['depth']}/{top['resolution']})")
        if not (dom.x0 <= weir["x"] <= dom.x1 and dom.z0 <= weir["bed"] and weir["bed"] + weir["height"] <= dom.z1):
            raise SceneError(f"weir: the crest (x = {weir['x']!r}, bed = {weir['bed']!r} + height = {weir['height']!r}) "
                             f"lies outside the domain x = {top['domain']['x']}, z = {top['domain']['z']}")
    for k, p in enumerate(top["probe"]):
        if p["x"] is not None and not dom.x0 <= p["x"] <= dom.x1:
            raise SceneError(f"key 'probe[{k}].x' = {p['x']!r}: outside the domain x = {top['domain']['x']} "
                             f"(probe '{p['name']}' would measure nothing)")
        if p["width"] is not None and p["width"] > dom.x1 - dom.x0:
            raise SceneError(f"key 'probe[{k}].width' = {p['width']!r}: wider than the domain x = {top['domain']['x']} "
                             f"(probe '{p['name']}' averages over sections dx apart across it)")
    names = [p["name"] for p in top["probe"]]
    reserved = set(RESERVED_SERIES)
    for k, p in enumerate(top["probe"]):
        if names.count(p["name"]) > 1:
            raise SceneError(f"probe[{k}]: name {p['name']!r} is used twice")
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", p["name"]):
            raise SceneError(f"probe[{k}]: name {p['name']!r} must be letters, digits and '_', starting with a letter")
        taken = {p["name"]} | ({p["name"] + "_upper", p["name"] + "_lower"} if p["type"] == "nappe" else set())
        clash = taken & (reserved | {n + s for n in names if n != p["name"] for s in ("", "_upper", "_lower")})
        if clash:
            raise SceneError(f"probe[{k}]: name {p['name']!r} clashes with the series {', '.join(sorted(clash))}")
    if any(pp["type"] == "nappe" and pp["h0"] is None for pp in top["probe"]):
        if inflow is None or inflow["discharge"] is None:
            raise SceneError("a nappe probe without 'h0' needs an inflow 'discharge' ([inflow] discharge = q) "
                             "to derive h0 from")
        if table_value(inflow["discharge"], 0.0) <= 0 or math.hypot(*top["gravity"]) == 0:
            raise SceneError(
                f"a nappe probe without 'h0' takes h0 from the Rehbock formula, which needs 'inflow.discharge' > 0 "
                f"at t = 0 (it is {inflow['discharge']!r}) and a gravity other than [0, 0] (it is "
                f"{top['gravity']!r}); give the probe its 'h0' [m]"
            )
    for k, p in enumerate(top["probe"]):
        if p["type"] == "nappe" and top["weir"] is not None:
            span = (p["X"][1] - p["X"][0]) * nappe_h0(top, p)
            if span > dom.x1 - dom.x0:
                raise SceneError(
                    f"key 'probe[{k}].X' = {p['X']!r}: the nappe probe '{p['name']}' spans (X1 - X0) h0 = {span:g} m, "
                    f"more than the domain x = {top['domain']['x']} (its bins are dx wide)")
        if p["type"] == "pool" and p["bed"] is None:
            if top["weir"] is None:
                raise SceneError(f"probe[{k}] ('{p['name']}'): a pool probe needs 'bed' [m] (or a [weir] whose bed it takes)")
            p["bed"] = float(top["weir"]["bed"])
        if p["type"] in ("gauge", "discharge", "profile", "pool") and p["x"] is None:
            raise SceneError(f"probe[{k}] ('{p['name']}'): a {p['type']} probe needs 'x' [m]")
        if p["type"] == "profile" and p["z"] is None:
            raise SceneError(f"probe[{k}] ('{p['name']}'): a profile probe needs 'z' = [z_min, z_max] [m]")
        if p["type"] == "nappe" and top["weir"] is None:
            raise SceneError(f"probe[{k}] ('{p['name']}'): a nappe probe needs a [weir] table (crest position)")
    st = top["steady_stop"]
    if st is not None:
        types = {p["name"]: p["type"] for p in top["probe"]}
        for key, want in (("discharge", "discharge"), ("level", "gauge"), ("inflow", "discharge"), ("pool", "pool")):
            if st[key] is not None and types.get(st[key]) != want:
                raise SceneError(f"key 'steady_stop.{key}' = {st[key]!r}: must name a {want} probe (probes: {', '.join(types) or 'none'})")
        imposed = inflow is not None and (inflow["discharge"] is not None or not isinstance(inflow["depth"], str))
        if st["inflow"] is None and not imposed:
            raise SceneError("key 'steady_stop': steady means q_out = q_in; without an [inflow] that imposes q "
                             "(a discharge, or a velocity and a depth), 'steady_stop.inflow' must name a discharge "
                             "probe for q_in")
        if st["level_tolerance"] is None and top["weir"] is None:
            raise SceneError("key 'steady_stop': 'head_tolerance' is relative to the head over a weir crest; "
                             "without a [weir] give 'level_tolerance' [m]")


def _check_starts(top: dict) -> None:
    """A weir start (METHOD §6) needs a [weir], an [inflow] with a discharge, a rectangle block
    and gravity; a Rehbock start's reservoir must fit under the domain's top (checked before
    the open boundaries and probes, whose sizes follow from the head: a discharge given in the
    wrong unit is then named as such)."""
    inflow = top["inflow"]
    for k, b in enumerate(top["fluid"]):
        if b["start"] != "given":
            if top["weir"] is None or inflow is None or inflow["discharge"] is None:
                raise SceneError(f"fluid[{k}]: start = {b['start']!r} needs a [weir] table and an [inflow] with a discharge")
            if b["shape"] != "rectangle":
                raise SceneError(f"fluid[{k}]: start = {b['start']!r} needs a rectangle block")
            if math.hypot(*top["gravity"]) == 0:
                raise SceneError(f"fluid[{k}]: start = {b['start']!r} needs a gravity other than 'gravity' = "
                                 f"{top['gravity']!r} (the Rehbock head follows from q and g)")
            if b["start"] == "rehbock":
                from ..hydraulics import rehbock_head

                weir = top["weir"]
                q = table_value(inflow["discharge"], 0.0)
                w = weir["height"]
                h0 = float(rehbock_head(q, w, math.hypot(*top["gravity"])))
                z_top = top["domain"]["z"][1]
                if not weir["bed"] + w + h0 < z_top:
                    raise SceneError(
                        f"fluid[{k}] start = 'rehbock': the inflow discharge q = {q:g} m^2/s over the weir (w = {w:g} m) "
                        f"needs a head h0 = {h0:.4g} m by Rehbock, a reservoir up to z = {weir['bed'] + w + h0:.4g} m, "
                        f"above the domain's top z = {z_top:g} m; raise the domain's top, or check the discharge "
                        f"(it is per metre of width, in m^2/s, not litres)"
                    )


def _check_cadence(top: dict) -> None:
    """At most MAX_FRAMES particle frames and MAX_SERIES_SAMPLES /series samples: beyond them
    the output interval is a slip (1e-6 for 1e-1) rather than a wish."""
    t_end = top["t_end"]
    for key, limit, what in (("output_interval", MAX_FRAMES, "frames"),
                             ("series_interval", MAX_SERIES_SAMPLES, "samples")):
        n = t_end / top[key]
        if n > limit:
            raise SceneError(
                f"key '{key}' = {top[key]!r}: t_end = {t_end!r} s asks for {n:,.0f} {what}, more than the limit "
                f"of {limit:,}; raise {key} or shorten t_end"
            )


def _resolve_start(top: dict) -> None:
    """Fill in the reservoir of a weir start (METHOD §6): depth and velocity of the block.

    rehbock: depth w + h0 with h0 from the Rehbock formula for the inflow discharge q, every
    particle moving at q/(w + h0); still: water at rest up to the crest (depth w).
    """
    for b in top["fluid"]:
        if b["start"] == "given":
            continue
        from ..hydraulics import rehbock_head

        weir, inflow = top["weir"], top["inflow"]
        g = math.hypot(*top["gravity"])
        q = table_value(inflow["discharge"], 0.0)
        w = weir["height"]
        if b["start"] == "rehbock":
            h0 = float(rehbock_head(q, w, g))
            b["z"] = [weir["bed"], weir["bed"] + w + h0]
            b["velocity"] = [q / (w + h0), 0.0]
            if isinstance(inflow["depth"], (int, float)):
                inflow["depth"] = w + h0  # METHOD §6: the reservoir depth is the inflow depth
        else:
            b["z"] = [weir["bed"], weir["bed"] + w]
            b["velocity"] = [0.0, 0.0]
        b["surface"] = None




def validate(data: dict, source: str = "", origin: str = "<python>") -> Scene:
    """Check a scene table and fill in defaults; raise :class:`SceneError` on the first problem.

    The table is checked against the schema, then the geometry against itself and the
    resolution.

    Parameters
    ----------
    data : dict
        The scene table.
    source : str, optional
        The scene's TOML text as given; default the table written as TOML.
    origin : str, default "<python>"
        Where the scene came from (a file's path, a built-in name).

    Returns
    -------
    Scene
        The validated scene.

    Raises
    ------
    SceneError
        On the first problem, naming the key, the value and the problem.
    """
    top = check_table(data, TOP, "")
    top["domain"] = check_table(top["domain"], DOMAIN, "domain")
    top["effects"] = check_table(top["effects"], EFFECTS, "effects")
    for listkey, schema in (("fluid", FLUID), ("wall", WALL), ("plate", PLATE), ("sink", SINK), ("probe", PROBE)):
        items = []
        for k, item in enumerate(top[listkey]):
            items.append(check_table(item, schema, f"{listkey}[{k}]"))
        top[listkey] = items
    for key, schema in (("inflow", INFLOW), ("outflow", OUTFLOW), ("weir", WEIR), ("steady_stop", STEADY)):
        if top[key] is not None:
            top[key] = check_table(top[key], schema, key)
    top["stability"] = check_table(top["stability"], STABILITY, "stability")
    for k, p in enumerate(top["plate"]):
        if p["layers"] is None:
            p["layers"] = top["wall_layers"]
    _check_wall_shapes(top)     # before anything builds a solid from a wall's keys
    if top["settle"] > 0:
        opened = [k for k in ("inflow", "outflow", "steady_stop") if top[k] is not None] + \
                 (["sink"] if top["sink"] else []) + \
                 (["remove_at"] if any(w["remove_at"] is not None for key in ("wall", "plate") for w in top[key]) else [])
        if opened:
            raise SceneError(f"key 'settle' = {top['settle']!r}: the water settles before t = 0 only in a closed scene, "
                             f"and this one has {', '.join(repr(k) for k in opened)}")
    derived = ("courant",) if top["courant"] is None else ()
    dx = spacing(top)
    if not (0 < dx < math.inf):  # both > 0 and finite, but their quotient under- or overflows
        raise SceneError(
            f"keys 'depth' = {top['depth']!r} and 'resolution' = {top['resolution']!r}: the particle spacing "
            f"dx = depth/resolution = {dx!r} m is not a positive finite number"
        )
    (x0, x1), (z0, z1) = top["domain"]["x"], top["domain"]["z"]
    cells = ((x1 - x0) / dx) * ((z1 - z0) / dx)
    if cells > MAX_LATTICE_CELLS:  # the geometric checks below work on the lattice
        raise SceneError(
            f"keys 'depth' = {top['depth']!r} and 'resolution' = {top['resolution']!r}: dx = {dx:.4g} m puts "
            f"{cells:.3g} lattice cells in the domain x = {top['domain']['x']}, z = {top['domain']['z']}, more than "
            f"{MAX_LATTICE_CELLS:.0e} (MAX_LATTICE_CELLS); lower the resolution or shrink the domain"
        )
    _check_courant(top)
    _check_starts(top)          # first: a head beyond the domain is named as such, not by a probe
    _check_open_boundaries(top)
    _resolve_start(top)
    if top["series_interval"] is None:
        top["series_interval"] = top["output_interval"] / 20.0
    _check_cadence(top)
    # an output_interval longer than t_end is fine: the run always writes frames at t = 0 and
    # t = t_end, so `--set t_end=0.05` shortens a scene without touching its intervals
    _check_geometry(top)
    return Scene(top, source=source or dumps_toml(data), origin=origin, derived=derived)

