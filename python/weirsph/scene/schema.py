"""The scene schema: every key a scene may hold, its type, default, unit and check.

A scene is plain data (a TOML file or the same content as Python objects).  Each table of
the schema below maps a key to a :class:`Key`; :func:`check_table` checks one table against
it and fills in the defaults.  Every error is a :class:`SceneError` naming the key, the value
and the problem.

Keys (units in brackets)::

    name, description          text
    depth                      the depth that sets the resolution, H [m]: dx = depth/resolution
    resolution                 depth/dx [-]; the domain holds at most MAX_LATTICE_CELLS (10^8)
                               cells of side dx
    t_end                      end time [s]
    output_interval            time between particle frames [s]; at most MAX_FRAMES (10,000)
                               frames: t_end/output_interval <= 10,000
    series_interval            time between /series samples [s] (default output_interval/20);
                               at most MAX_SERIES_SAMPLES (10^6): t_end/series_interval <= 10^6
    integrator                 time integrator: "rk4" (default) or "symplectic" (INTEGRATORS)
    courant                    acoustic Courant number Cr of dt = Cr dx/(c0 + |u|max) [-]
                               (default: the integrator's, INTEGRATORS)
    c0                         reference sound speed [m/s] > 0 or "auto" (10 max(|u|, sqrt(2 g H_ref)),
                               which needs a gravity other than [0, 0])
    rho0                       reference density [kg/m^3]
    gravity                    [gx, gz] [m/s^2]
    datum_z                    elevation of the potential-energy datum [m]
    wall_layers                dummy layers behind each wetted wall face (4 to 64); a wall thinner
                               than wall_layers dx gets the rest behind it, beyond the domain
                               or in another wall (scene.geometry)
    repulsion_coefficient      wall repulsion D = coefficient * 2 |g| H_ref [-]
    cell_order_interval        steps between re-orderings of the particle store by cell
                               (default 25; 0: never): neighbours stay near in memory
    nu                         kinematic viscosity [m^2/s] of the laminar viscosity term
                               (Morris et al. 1997, no-slip walls); 0 (default): inviscid, off
    figures                    figure names drawn by `weirsph plot`
    [domain]  x, z             [min, max] of the region particles may occupy [m]
    [effects]                  hydrostatic_correction, wall_repulsion (true/false);
                               wall_suction (default false): dummy pressures below zero
                               kept, not clamped (an attached sheet over a convex crest)
    [[fluid]]                  shape = "rectangle" (x, z) or "polygon" (points);
                               velocity [u, w] [m/s]; pressure = "hydrostatic" | "zero";
                               surface: free-surface elevation for the hydrostatic start [m]
    [[wall]]                   name; shape = "rectangle" (x, z) [m] or "polygon" (points =
                               [[x, z], ...] [m], any shape: dummies follow its boundary;
                               arcs = [[k, xc, zc, turn], ...]: the edge from point k to
                               the next is a circular arc about (xc, zc), turn = +1
                               counter-clockwise, -1 clockwise) or "ogee": the WES
                               standard crest (vertical upstream face) with its apex at
                               crest = [x, z], for design_head Hd, standing height [m]
                               above its floor, toe_radius [m] (default Hd/2; 0: none)
    [[plate]]                  name; x (upstream face), z = [bottom, top] [m], layers (its
                               thickness in dx), remove_at (a gate); bevel [degrees from
                               the vertical]: the crest one dx wide at the upstream face,
                               the downstream face cut back at that angle (layers >= wall_layers)
    [outflow]                  x, layers; depth (a number or [[t, value], ...]) and bed: a
                               tailwater held at that depth (effects/tailwater.py); without
                               them a free outflow

Every number is finite and within +-MAX_MAGNITUDE (1e12), inside arrays and tables too
(gravity, velocities, intervals, polygon points, the [[t, value], ...] tables of the inflow).  An [inflow] and an [outflow] together lie
in flow order, in +x: outflow.x downstream of inflow.x by at least the kernel support 3 dx, and
no fluid starts upstream of inflow.x (in the inflow buffer) or downstream of outflow.x; an
inflow's discharge and velocity are >= 0.  A [weir] is at least dx high and inside the domain,
as is the x of every probe; a probe's width, and a nappe probe's X range times h0, are at most
the domain's length; layers (wall, plate, buffer) are at most MAX_LAYERS (64), a profile's
points at most MAX_PROBE_POINTS (10,000).

Two depths, two meanings:

- ``depth`` (the key) sets the particle spacing, dx = depth/resolution, and nothing else;
- the *reference depth* H_ref = max(depth, tallest fluid block) (:func:`reference_depth`)
  scales time (t* = t sqrt(g/H_ref)), the sound speed of ``c0 = "auto"`` and the wall
  repulsion strength D.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

__all__ = ["SceneError", "Key", "MAX_FRAMES", "MAX_SERIES_SAMPLES", "MAX_MAGNITUDE", "MAX_LATTICE_CELLS", "MAX_LAYERS", "MAX_PROBE_POINTS", "Integrator", "INTEGRATORS", "RESERVED_SERIES", "FIGURES", "TOP", "DOMAIN",
           "EFFECTS", "FLUID", "WALL", "PLATE", "SINK", "INFLOW", "OUTFLOW", "WEIR", "PROBE", "STEADY",
           "STABILITY", "check_table", "table_value", "table_max", "reference_depth", "required_c0"]


#: series every run writes (solver.SERIES) and those of the built-in effects: probe names must differ
RESERVED_SERIES = (
    "time", "step", "dt", "E_pot", "E_kin", "max_drho", "n_fluid", "n_total", "n_present", "n_injected",
    "n_deleted", "inflow_depth", "inflow_velocity", "inflow_buffer_count", "inflow_returned",
    "outflow_buffer_count", "outflow_depth", "outflow_velocity", "outflow_removed", "jump_position",
)


#: most particle frames a run may ask for (t_end/output_interval): each frame stores every
#: particle (7 fields), and 10,000 frames of 10,000 particles are already about 5 GB
MAX_FRAMES = 10_000
#: most /series samples a run may ask for (t_end/series_interval)
MAX_SERIES_SAMPLES = 1_000_000
#: most lattice cells (spacing dx) in the domain: validation itself builds masks of the lattice
#: to check the geometry, and 10^8 cells of particles would take some 20 GB
MAX_LATTICE_CELLS = 1e8
#: largest magnitude of any number in a scene: squares and products of a few such numbers
#: (c0^2, rho0 c0^2, a coordinate over dx) stay far from overflow
MAX_MAGNITUDE = 1e12


class SceneError(ValueError):
    """A scene that cannot run, with the offending key and value in the message."""


NUMBER = (int, float)


def _positive(v):
    return None if v > 0 else "must be > 0"


def _nonnegative(v):
    return None if v >= 0 else "must be >= 0"


def _sound_speed(v):
    return None if isinstance(v, str) or v > 0 else "must be > 0 [m/s] (or \"auto\")"


@dataclass(frozen=True)
class Integrator:
    """A time integrator of fortran/time_stages.f90 and its Courant limits."""

    routine: str          #: the core's step scheme (core.SCHEMES, fortran/time_stages.f90)
    work: tuple           #: ParticleStore work arrays it takes after the rates, in order
    sweeps: int           #: force sweeps per step
    courant: float        #: default Cr
    courant_max: float    #: largest Cr accepted
    note: str             #: why courant_max, for the error message


#: time integrators a scene may name (key 'integrator'); the first is the default
INTEGRATORS = {
    # RK4 on the acoustic waves of SPH is stable to roughly Cr = 1.3 to 1.5; beyond 1 the
    # dt is no longer conservative, so refuse it (METHOD §3 suggests 0.5 to 0.75).
    "rk4": Integrator("rk4_step", ("y0", "acc"), 4, 0.5, 1.0,
                      "values above 1 are unstable with RK4 (0.5 to 0.75 recommended)"),
    # The symplectic scheme (position Verlet, DualSPHysics) is stable on an oscillation for
    # |omega dt| < 2 against RK4's 2.83, so its limit is about 0.7 of RK4's. Measured on the
    # tank at H/dx = 10 to t* = 13: RK4 ran at Cr = 1.3 and blew up at 1.4, symplectic ran
    # at 0.95 and blew up at 1.0. Its default 0.4 and limit 0.7 are the same fractions of
    # that limit as RK4's 0.5 and 1.0 (about 0.4 and 0.7).
    "symplectic": Integrator("symplectic_step", ("y0",), 2, 0.4, 0.7,
                             "values above 0.7 are unstable with the symplectic scheme (0.4 recommended)"),
}


#: most dummy, plate or buffer layers: four cover the kernel support, more only cost memory
MAX_LAYERS = 64
#: most points of a profile probe
MAX_PROBE_POINTS = 10_000


def _layers(v):
    if v < 4:
        return "must be >= 4: four dummy layers are needed to cover the 3 dx kernel support"
    return None if v <= MAX_LAYERS else f"must be <= {MAX_LAYERS} (MAX_LAYERS): four cover the 3 dx kernel support"


def _plate_layers(v):
    if v < 1:
        return "must be >= 1 (a plate is at least one lattice column thick)"
    return None if v <= MAX_LAYERS else f"must be <= {MAX_LAYERS} (MAX_LAYERS); a thicker wall is a [[wall]]"


def _probe_points(v):
    if v < 1:
        return "must be > 0"
    return None if v <= MAX_PROBE_POINTS else f"must be <= {MAX_PROBE_POINTS:,} (MAX_PROBE_POINTS)"


def _interval(v):
    if len(v) != 2 or not all(isinstance(a, NUMBER) and not isinstance(a, bool) for a in v):
        return "must be a pair of numbers [min, max]"
    if not v[0] < v[1]:
        return "must be increasing: [min, max] with min < max"
    return None


def vector2(v):
    if len(v) != 2 or not all(isinstance(a, NUMBER) and not isinstance(a, bool) for a in v):
        return "must be a pair of numbers"
    return None


@dataclass(frozen=True)
class Key:
    """One key of a scene table: accepted types, default, check, and what it means."""

    types: tuple
    default: Any = None
    check: Any = None             #: value -> None or the problem, as text
    required: bool = False
    choices: tuple | None = None
    doc: str = ""                 #: meaning and unit


TOP = {
    "name": Key((str,), "scene"),
    "description": Key((str,), ""),
    "depth": Key(NUMBER, required=True, check=_positive,
                 doc="the depth that sets the resolution [m]: dx = depth/resolution; t*, c0 = \"auto\" and "
                     "the repulsion strength use the reference depth instead (reference_depth)"),
    "resolution": Key(NUMBER, required=True, check=_positive, doc="depth/dx [-]"),
    "t_end": Key(NUMBER, required=True, check=_positive),
    "output_interval": Key(NUMBER, required=True, check=_positive),
    "series_interval": Key(NUMBER, None, check=_positive),
    "integrator": Key((str,), "rk4", choices=tuple(INTEGRATORS)),
    "courant": Key(NUMBER, None),  # range checked by _check_courant: it depends on the integrator
    "c0": Key(NUMBER + (str,), "auto", check=_sound_speed,
              doc="reference sound speed [m/s] or \"auto\": 10 max(|u|max, sqrt(2 g H_ref)), H_ref the "
                  "reference depth (required_c0)"),
    "rho0": Key(NUMBER, 1000.0, check=_positive),
    "gravity": Key((list,), [0.0, -9.81], check=vector2),
    "datum_z": Key(NUMBER, 0.0),
    "wall_layers": Key((int,), 4, check=_layers,
                       doc="dummy layers behind each wetted wall face [-]; a thinner wall gets the rest "
                           "behind it (scene.geometry.backing)"),
    "repulsion_coefficient": Key(NUMBER, 1.0, check=_nonnegative,
                                 doc="wall repulsion D = coefficient * 2 |g| H_ref [-], H_ref the reference depth"),
    "settle": Key(NUMBER, 0.0, check=_nonnegative,
                  doc="time the water settles into its walls, damped, before t = 0 [s] (solver.Simulation.settle); "
                      "closed scenes only"),
    "cell_order_interval": Key((int,), 25, check=_nonnegative,
                               doc="steps between re-orderings of the particle store by neighbour-search cell, so "
                                   "that neighbours stay near in memory (solver.Simulation.order_by_cell); 0: never"),
    "nu": Key(NUMBER, 0.0, check=_nonnegative,
              doc="kinematic viscosity [m^2/s]; > 0 switches the laminar viscosity on (effects/viscosity.py)"),
    "figures": Key((list,), ["pressure_snapshot", "energy_drift"]),
    "domain": Key((dict,), required=True),
    "effects": Key((dict,), {}),
    "fluid": Key((list,), required=True),
    "wall": Key((list,), []),
    "plate": Key((list,), []),
    "sink": Key((list,), []),
    "probe": Key((list,), []),
    "inflow": Key((dict,), None),
    "outflow": Key((dict,), None),
    "weir": Key((dict,), None),
    "steady_stop": Key((dict,), None),
    "stability": Key((dict,), {}),
}
DOMAIN = {"x": Key((list,), required=True, check=_interval), "z": Key((list,), required=True, check=_interval)}
EFFECTS = {
    "hydrostatic_correction": Key((bool,), True),
    "wall_repulsion": Key((bool,), True),
    "wall_suction": Key((bool,), False),
}
FLUID = {
    "name": Key((str,), None),
    "shape": Key((str,), "rectangle", choices=("rectangle", "polygon")),
    "x": Key((list,), None, check=_interval),
    "z": Key((list,), None, check=_interval),
    "points": Key((list,), None),
    "velocity": Key((list,), [0.0, 0.0], check=vector2),
    "pressure": Key((str,), "hydrostatic", choices=("hydrostatic", "zero")),
    "surface": Key(NUMBER, None),
    "start": Key((str,), "given", choices=("given", "rehbock", "still")),
}
WALL = {
    "name": Key((str,), None),
    "shape": Key((str,), "rectangle", choices=("rectangle", "polygon", "ogee")),
    "x": Key((list,), None, check=_interval),
    "z": Key((list,), None, check=_interval),
    "points": Key((list,), None),
    "arcs": Key((list,), None),
    "crest": Key((list,), None, check=vector2),
    "design_head": Key(NUMBER, None, check=_positive),
    "height": Key(NUMBER, None, check=_positive),
    "toe_radius": Key(NUMBER, None, check=_nonnegative),
    "remove_at": Key(NUMBER, None, check=_nonnegative),
}


def _bevel(v):
    return None if 0 < v < 90 else "must be an angle from the vertical in (0, 90) degrees"


def _buffer_layers(v):
    if v < 3:
        return "must be >= 3: the buffer must be at least kappa d = 3 dx wide (METHOD §5)"
    return None if v <= MAX_LAYERS else f"must be <= {MAX_LAYERS} (MAX_LAYERS): 3 cover the kernel support"


def time_table(v):
    """A constant (number) or a table [[t, value], ...] with increasing t."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return None
    if (
        not isinstance(v, list)
        or len(v) < 1
        or any(vector2(row) if isinstance(row, list) else True for row in v)
    ):
        return "must be a number or a table [[t, value], ...]"
    ts = [row[0] for row in v]
    if any(b <= a for a, b in zip(ts, ts[1:])):
        return "table times must increase"
    return None


def inflow_table(v):
    """A time table of an inflow's discharge or velocity: values >= 0 (water comes in)."""
    msg = time_table(v)
    if msg:
        return msg
    rows = [v] if isinstance(v, (int, float)) else [row[1] for row in v]
    if min(rows) < 0:
        return "must be >= 0: an inflow brings water in (the flow runs in +x)"
    return None


PLATE = {
    "name": Key((str,), None),
    "x": Key(NUMBER, required=True),
    "z": Key((list,), required=True, check=_interval),
    "layers": Key((int,), None, check=_plate_layers),
    "remove_at": Key(NUMBER, None, check=_nonnegative),
    "bevel": Key(NUMBER, None, check=_bevel),
}
SINK = {
    "name": Key((str,), None),
    "x": Key((list,), required=True, check=_interval),
    "z": Key((list,), required=True, check=_interval),
}
INFLOW = {
    "x": Key(NUMBER, required=True),
    "bed": Key(NUMBER, required=True),
    "layers": Key((int,), 4, check=_buffer_layers),
    "discharge": Key(NUMBER + (list,), None, check=inflow_table),
    "velocity": Key(NUMBER + (list,), None, check=inflow_table),
    "depth": Key(NUMBER + (list, str), required=True),
    "level_x": Key(NUMBER, None),
    "level_time": Key(NUMBER, 0.1, check=_positive),
}
def tailwater_table(v):
    """A time table of a tailwater depth: values > 0."""
    msg = time_table(v)
    if msg:
        return msg
    rows = [v] if isinstance(v, (int, float)) else [row[1] for row in v]
    if min(rows) <= 0:
        return "must be > 0: the depth of the tailwater the outflow holds [m]"
    return None


OUTFLOW = {
    "x": Key(NUMBER, required=True),
    "layers": Key((int,), 4, check=_buffer_layers),
    # a tailwater: the buffer holds this depth over ``bed`` (effects/tailwater.py); absent: a free outflow
    "depth": Key(NUMBER + (list,), None, check=tailwater_table),
    "bed": Key(NUMBER, None),
    # a tailwater that lets long waves out (the shallow-water invariants) instead of a fixed level
    "absorbing": Key((bool,), False),
    "relax_time": Key(NUMBER, 2.0, check=_positive),
    # a tailwater that holds a hydraulic jump at x = hold_jump_at, as a tailgate is set in a
    # flume: its level follows the jump's position (effects/tailwater.py, hold_gain, hold_time)
    "hold_jump_at": Key(NUMBER, None),
    "hold_gain": Key(NUMBER, 0.025, check=_positive),
    "hold_time": Key(NUMBER, 10.0, check=_positive),
}
WEIR = {
    "x": Key(NUMBER, required=True),
    "bed": Key(NUMBER, required=True),
    "height": Key(NUMBER, required=True, check=_positive),
}
PROBE = {
    "name": Key((str,), required=True),
    "type": Key((str,), required=True, choices=("gauge", "discharge", "nappe", "profile", "pool")),
    "x": Key(NUMBER, None),
    "z": Key((list,), None, check=_interval),
    "points": Key((int,), 41, check=_probe_points),
    "quantity": Key((str,), "u", choices=("u", "w", "p")),
    "X": Key((list,), [-1.0, 2.0], check=_interval),
    "h0": Key(NUMBER, None, check=_positive),
    "width": Key(NUMBER, None, check=_positive),
    "bed": Key(NUMBER, None),               # pool probe: the bed under the section [m] (default the weir's)
}
#: the steady-state stop (effects/steady_stop.py); each tolerance is stated in the quantity it guards
STEADY = {
    "discharge": Key((str,), required=True),   # discharge probe downstream: q_out
    "level": Key((str,), required=True),       # level gauge upstream of the weir
    "inflow": Key((str,), None),               # discharge probe for q_in (default: the imposed inflow discharge)
    "pool": Key((str,), None),                 # pool probe under the nappe, which must settle too
    "window": Key(NUMBER, 0.5, check=_positive),
    "after": Key(NUMBER, 0.0, check=_nonnegative),
    # |mean q_out over the window / q_in - 1|: mass balance, the steady state's definition
    "balance_tolerance": Key(NUMBER, 0.01, check=_positive),
    # change of q_out between the window's halves, relative to q_in (q and Cd one to one)
    "discharge_tolerance": Key(NUMBER, 0.01, check=_positive),
    # change of the head over the weir crest (level - crest) between the halves, relative to
    # the head (Cd goes as head^-3/2: 0.005 is 0.75 % in Cd); needs a [weir]
    "head_tolerance": Key(NUMBER, 0.005, check=_positive),
    # the same as a level change in metres, instead of head_tolerance (a scene without a weir)
    "level_tolerance": Key(NUMBER, None, check=_positive),
    # change of the pool depth (pool level - its bed) between the halves, relative to the depth
    "pool_tolerance": Key(NUMBER, 0.02, check=_positive),
}
#: the instability detector (solver.health.check_health): a run stops with a message
#: naming the time, the quantity and the particle when one of these is exceeded
STABILITY = {
    # |rho/rho0 - 1| of any water particle: the 1 % design rule of c0 (METHOD §1) with margin
    "max_density_deviation": Key(NUMBER, 0.05, check=_positive),
    # rise of total mechanical energy of a scene without inflow, as a fraction of its initial
    # potential energy above its lowest water particle (0: off); without an inflow an inviscid
    # flow can only lose energy (to the scheme's dissipation, an outflow or a sink)
    "max_energy_growth": Key(NUMBER, 0.02, check=_nonnegative),
    # |u|/c0 of any water particle; weak compressibility assumes |u| <= c0/10
    "max_mach": Key(NUMBER, 0.5, check=_positive),
}
FIGURES = ("pressure_snapshot", "energy_drift", "head_history", "nappe_profiles", "weir_profiles", "streamlines",
           "discharges")


def _all_finite(v) -> bool:
    """No NaN or infinity anywhere in v, a number or an array (of arrays); the tables of an
    array of tables ([[fluid]], ...) are checked one by one, each against its own schema."""
    if isinstance(v, float):
        return math.isfinite(v)
    if isinstance(v, list):
        return all(_all_finite(a) for a in v)
    return True


def _largest(v) -> float:
    """The largest magnitude of a number or of the numbers in an array (of arrays); 0 for text."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return abs(v)
    if isinstance(v, list):
        return max((_largest(a) for a in v), default=0.0)
    return 0.0


def _type_name(types):
    names = {int: "integer", float: "number", str: "string", bool: "true/false", list: "array", dict: "table"}
    return " or ".join(dict.fromkeys(names[t] for t in types))


def check_table(table: dict, schema: dict, where: str) -> dict:
    """Check one table against its schema (unknown keys, required keys, types, finiteness,
    choices, the key's own check) and return it with the defaults filled in."""
    if not isinstance(table, dict):
        raise SceneError(f"{where or 'scene'}: expected a table, got {table!r}")
    for key in table:
        if key not in schema:
            raise SceneError(
                f"unknown key '{where + '.' if where else ''}{key}' (value {table[key]!r}); "
                f"allowed keys here: {', '.join(sorted(schema))}"
            )
    out = {}
    for key, spec in schema.items():
        path = f"{where}.{key}" if where else key
        if key not in table or (table[key] is None and spec.default is None and not spec.required):
            if spec.required:
                raise SceneError(f"missing required key '{path}'")
            out[key] = copy.deepcopy(spec.default)
            continue
        v = table[key]
        ok = isinstance(v, spec.types) and not (isinstance(v, bool) and bool not in spec.types)
        if not ok:
            raise SceneError(f"key '{path}' = {v!r}: wrong type {type(v).__name__}, expected {_type_name(spec.types)}")
        if isinstance(v, float) and not math.isfinite(v):
            raise SceneError(f"key '{path}' = {v!r}: must be finite")
        if isinstance(v, list) and not _all_finite(v):
            raise SceneError(f"key '{path}' = {v!r}: every entry must be finite")
        if _largest(v) > MAX_MAGNITUDE:
            every = "every entry" if isinstance(v, list) else "it"
            raise SceneError(f"key '{path}' = {v!r}: {every} must lie within +-{MAX_MAGNITUDE:g} (SI units: m, s, "
                             f"m/s, kg/m^3); a number this large is a slip")
        if spec.choices and v not in spec.choices:
            raise SceneError(f"key '{path}' = {v!r}: must be one of {', '.join(map(repr, spec.choices))}")
        if spec.check is not None:
            msg = spec.check(v)
            if msg:
                raise SceneError(f"key '{path}' = {v!r}: {msg}")
        out[key] = copy.deepcopy(v)
    return out



def table_value(v, t: float) -> float:
    """A constant or a [[t, value], ...] table (linear interpolation, held at the ends) at t."""
    if isinstance(v, (int, float)):
        return float(v)
    ts = [row[0] for row in v]
    vs = [row[1] for row in v]
    if t <= ts[0]:
        return float(vs[0])
    for (t0, v0), (t1, v1) in zip(zip(ts, vs), zip(ts[1:], vs[1:])):
        if t <= t1:
            return float(v0 + (v1 - v0) * (t - t0) / (t1 - t0))
    return float(vs[-1])


def table_max(v) -> float:
    return float(v) if isinstance(v, (int, float)) else float(max(row[1] for row in v))


def nappe_h0(data: dict, probe: dict) -> float:
    """The head h0 [m] of a nappe probe's units X = x/h0, Z = z/h0: the probe's own ``h0``,
    else the Rehbock head of the inflow discharge at t = 0 over the weir (validation has made
    sure one of the two exists)."""
    if probe["h0"] is not None:
        return float(probe["h0"])
    from ..hydraulics import rehbock_head

    q = table_value(data["inflow"]["discharge"], 0.0)
    return float(rehbock_head(q, data["weir"]["height"], math.hypot(*data["gravity"])))


def reference_depth(data: dict) -> float:
    """The reference depth H_ref [m]: the larger of the key ``depth`` and the tallest fluid block
    (its height along -g where the gravity is tilted).

    H_ref scales time (t* = t sqrt(g/H_ref)), the sound speed of ``c0 = "auto"`` and the wall
    repulsion D = coefficient 2 g H_ref.  The key ``depth`` alone sets dx = depth/resolution.
    """
    h = data["depth"]
    gx, gz = (float(v) for v in data.get("gravity", (0.0, -9.81)))
    tilted = gx != 0.0
    for b in data["fluid"]:
        if b["shape"] == "rectangle":
            pts = [[b["x"][i], b["z"][j]] for i in (0, 1) for j in (0, 1)]
        else:
            pts = b["points"]
        if tilted:   # heights along -g: a block tilted with its gravity keeps its depth
            g = math.hypot(gx, gz)
            zs = [-(gx * p[0] + gz * p[1]) / g for p in pts]
        else:
            zs = [p[1] for p in pts]
        top = b["surface"] if b["surface"] is not None else max(zs)
        h = max(h, top - min(zs))
    return h


def required_c0(data: dict) -> float:
    """The 1 % rule of METHOD §1: c0 = 10 max(|u|max, sqrt(2 g H_ref)) [m/s], H_ref the
    :func:`reference_depth`."""
    g = math.hypot(*data["gravity"])
    umax = max((math.hypot(*b["velocity"]) for b in data["fluid"]), default=0.0)
    inflow = data.get("inflow")
    if inflow is not None:
        if inflow["velocity"] is not None:
            umax = max(umax, abs(table_max(inflow["velocity"])))
        elif isinstance(inflow["depth"], str):  # measured: the reference depth stands for H
            umax = max(umax, abs(table_max(inflow["discharge"])) / data["depth"])
        else:
            # q/H at the smallest positive depth of the table
            d = inflow["depth"]
            depths = [d] if isinstance(d, (int, float)) else [r[1] for r in d if r[1] > 0]
            umax = max(umax, abs(table_max(inflow["discharge"])) / min(depths))
    return 10.0 * max(umax, math.sqrt(2.0 * g * reference_depth(data)))


