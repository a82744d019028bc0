"""Property-based tests of the scene validator and the command line (hypothesis).

Generated scenes, generated ``--set`` values and mutated built-in scenes (a key removed, a
value replaced by NaN, an infinity, a string, a huge or negative number, a list or a table, a
nested table flattened into its parent) must either validate, and then compile with nothing
but a SceneError, or be refused with one SceneError whose one-line message names a key; never
another exception.  A value made non-finite is named by its own key.  Through the command
line (in process), a refused ``--set`` exits 2 with one line ``weirsph: error: ...`` naming a
key on stderr and writes nothing.

Accepted scenes must survive their TOML form (as run files and checkpoints store them) and are
compiled (particles at t = 0, the effects that run), while their lattice holds at most MAX_CELLS
cells: a scene asking for more is the problem-size estimate's to refuse, not the validator's.
The long profile also takes three time steps of each accepted scene of at most MAX_STEPPED
particles (they end, go unstable or are refused by an effect's start; nothing else).

The default suite runs a bounded number of examples (139 s on a 2-core AMD EPYC); ``-m slow`` runs the long
profile and prints the counts of examples tried, refused and accepted (``-s`` shows them).
Both draw their examples derandomized, the same ones on every run and machine, under the "ci"
profile that tests/conftest.py loads by default; ``HYPOTHESIS_PROFILE=dev`` draws fresh ones.
"""

from __future__ import annotations

import copy
import math
import re
import tempfile
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scene_tables import builtin_table

from weirsph import builtin_scenes, cli, compile_scene
from weirsph.scene import SceneError, apply_overrides, load_scene, validate
from weirsph.scene import schema

BUILTINS = sorted(builtin_scenes())
#: lattice cells above which an accepted scene is not compiled in these tests
MAX_CELLS = 400_000

#: every name a message may use for a key: the schema's keys and tables, and the labels of
#: array-of-tables entries (fluid[0], wall[2] ...)
KEY_NAMES = sorted(
    {k for table in (schema.TOP, schema.DOMAIN, schema.EFFECTS, schema.FLUID, schema.WALL, schema.PLATE,
                     schema.SINK, schema.INFLOW, schema.OUTFLOW, schema.WEIR, schema.PROBE, schema.STEADY,
                     schema.STABILITY) for k in table},
    key=len, reverse=True,
)
NAMES_KEY = re.compile(r"(?<![A-Za-z_])(" + "|".join(map(re.escape, KEY_NAMES)) + r")(?![A-Za-z_])")

#: counts of the examples of each property: tried, refused, accepted, compiled, ...
COUNTS: dict[str, Counter] = {}


def count(prop: str, outcome: str) -> None:
    COUNTS.setdefault(prop, Counter())[outcome] += 1


# ---------------------------------------------------------------------------- values
SPECIAL = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e300, 1e-300, 5e-324, -1.0, -1e9, 0, 0.0, -0.0, 1,
           10**18, -(10**18), 2**63 - 1, "text", "", "auto", True, False, [], [1.0], [math.nan, 0.0], [0.0, math.inf],
           [1.0, 0.0], [[0.0, 1.0]], [[0.0, math.nan], [1.0, 2.0]], [[1.0, 0.0], [0.0, 1.0]], ["a", "b"], {},
           {"x": 1.0}, {"x": [0.0, 1.0], "z": [0.0, 1.0]}]
NONFINITE = [math.nan, math.inf, -math.inf]

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-(2**63), 2**63 - 1))
values = st.one_of(
    st.sampled_from(SPECIAL),
    numbers,
    st.text(max_size=6),
    st.lists(numbers, max_size=3),
    st.lists(st.lists(numbers, min_size=2, max_size=2), min_size=1, max_size=3),
)


# ---------------------------------------------------------------------------- paths in a table
def paths(node, prefix=()):
    """Every path (a tuple of keys and indices) to a value inside a scene table."""
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            out.append(prefix + (k,))
            out += paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.append(prefix + (i,))
            out += paths(v, prefix + (i,))
    return out


def key_of(path) -> str:
    """The scene key a path lies in, as messages name it: 'fluid[0].velocity' for
    ('fluid', 0, 'velocity', 1); an index into an array of numbers belongs to its array."""
    out = ""
    for k, p in enumerate(path):
        if isinstance(p, int):
            if k + 1 < len(path) and isinstance(path[k + 1], str):  # an array of tables
                out += f"[{p}]"
            else:
                break
        else:
            out += f".{p}" if out else p
    return out


def parent_of(data, path):
    node = data
    for p in path[:-1]:
        node = node[p]
    return node


def mutate(data: dict, path, kind: str, value=None) -> dict:
    data = copy.deepcopy(data)
    parent, last = parent_of(data, path), path[-1]
    if kind == "remove":
        del parent[last]
    elif kind == "replace":
        parent[last] = copy.deepcopy(value)
    elif kind == "flatten":
        v = parent[last]
        if isinstance(v, dict) and isinstance(parent, dict):  # its keys moved up into the parent table
            del parent[last]
            parent.update(v)
        elif isinstance(v, dict):  # a table inside an array: its values only
            parent[last] = list(v.values())
        elif isinstance(v, list):  # [[t, q], ...] -> [t, q, ...], [a, b] -> a
            flat = [a for row in v for a in (row if isinstance(row, list) else [row])]
            parent[last] = flat if any(isinstance(row, list) for row in v) else (v[0] if v else v)
        else:
            parent[last] = [v]
    return data


# ---------------------------------------------------------------------------- the property
def cells(scene) -> float:
    d = scene["domain"]
    return ((d["x"][1] - d["x"][0]) / scene.dx) * ((d["z"][1] - d["z"][0]) / scene.dx)  # inf, not 1/0, for dx ~ 1e-160


def check_scene(prop: str, data, named: str | None = None) -> str:
    """Validate (and, if accepted and small, compile) a scene table: accepted, or refused by
    one SceneError whose one-line message names a key (``named`` if given); anything else
    fails the test.  Returns the outcome."""
    count(prop, "tried")
    try:
        scene = validate(data)
    except SceneError as e:
        assert_names_a_key(str(e), named)
        count(prop, "refused")
        return "refused"
    count(prop, "accepted")
    assert_round_trip(scene)
    if not cells(scene) <= MAX_CELLS:
        count(prop, "accepted, too large to compile here")
        return "accepted"
    try:
        compiled = compile_scene(scene)
    except SceneError as e:
        assert_names_a_key(str(e), None)
        count(prop, "accepted, refused by compile")
        return "refused"
    count(prop, "accepted and compiled")
    if STEPS and compiled.store.n <= MAX_STEPPED:
        take_steps(prop, compiled)
    return "accepted"


#: steps taken from each accepted scene of at most MAX_STEPPED particles (the long profile sets it)
STEPS = 0
MAX_STEPPED = 5000


def take_steps(prop: str, compiled) -> None:
    """A few time steps: they end, go unstable (InstabilityError, exit 3 in a run) or are
    refused by an effect's start (SceneError); nothing else."""
    from weirsph.solver import InstabilityError, Simulation

    try:
        sim = Simulation(compiled)
        for _ in range(STEPS):
            sim.step(float(compiled.scene["series_interval"]))
            sim.check_health(sim.sample(sim.last_dt))
    except SceneError as e:
        assert_names_a_key(str(e), None)
        count(prop, "stepped, refused at the start")
        return
    except InstabilityError:
        count(prop, "stepped, unstable")
        return
    count(prop, f"stepped {STEPS} steps")


def assert_round_trip(scene) -> None:
    """The scene as a run file and a checkpoint store it (TOML) reads back to the same table."""
    import tomllib

    assert validate(tomllib.loads(scene.to_toml())).data == scene.data


def assert_names_a_key(msg: str, named: str | None) -> None:
    assert msg and "\n" not in msg, repr(msg)
    if named is not None:
        assert named in msg, f"{named!r} not named in: {msg}"
    else:
        assert NAMES_KEY.search(msg), f"no key named in: {msg}"


# ---------------------------------------------------------------------------- mutated built-in scenes
TABLES = {name: builtin_table(name) for name in BUILTINS}
PATHS = {name: paths(TABLES[name]) for name in BUILTINS}


@st.composite
def mutations(draw):
    name = draw(st.sampled_from(BUILTINS))
    path = draw(st.sampled_from(PATHS[name]))
    kind = draw(st.sampled_from(["remove", "replace", "replace", "replace", "flatten"]))
    value = draw(values) if kind == "replace" else None
    return name, path, kind, value


def _mutated(case, prop):
    name, path, kind, value = case
    data = mutate(TABLES[name], path, kind, value)
    # a number made NaN or infinite is refused by its own key's name
    named = key_of(path) if kind == "replace" and isinstance(value, float) and not math.isfinite(value) else None
    check_scene(prop, data, named)


@settings(max_examples=1500, deadline=None)
@given(mutations())
def test_mutated_builtin_scenes_validate_or_are_refused_naming_a_key(case):
    _mutated(case, "mutated")


@settings(max_examples=300, deadline=None)
@given(name=st.sampled_from(BUILTINS), data=st.data())
def test_nonfinite_anywhere_is_refused_by_its_key(name, data):
    """NaN or an infinity in place of any number, inside arrays and tables too."""
    numeric = [p for p in PATHS[name] if isinstance(parent_of(TABLES[name], p)[p[-1]], (int, float))
               and not isinstance(parent_of(TABLES[name], p)[p[-1]], bool)]
    path = data.draw(st.sampled_from(numeric))
    bad = data.draw(st.sampled_from(NONFINITE))
    assert check_scene("nonfinite", mutate(TABLES[name], path, "replace", bad), key_of(path)) == "refused"


# ---------------------------------------------------------------------------- generated scenes
@st.composite
def time_tables(draw, lo, hi):
    """A constant or an increasing [[t, value], ...] table with values in [lo, hi]."""
    if draw(st.booleans()):
        return draw(st.floats(lo, hi))
    ts = sorted(set(draw(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=3))))
    return [[t, draw(st.floats(lo, hi))] for t in ts]


@st.composite
def generated_scenes(draw):
    """A tank or a channel made up from its dimensions: domain, bed and side walls, one fluid
    block (rectangle or polygon), optional inflow and outflow (in either order), probes; then
    up to two of its values replaced by anything (:data:`values`) or removed."""
    depth = draw(st.floats(0.05, 1.0))
    res = draw(st.one_of(st.integers(3, 12), st.floats(3.0, 12.0)))
    dx = depth / res
    length = draw(st.floats(1.0, 5.0)) * depth
    wall = draw(st.floats(0.5, 5.0)) * dx
    top = draw(st.floats(1.2, 3.0)) * depth
    h = draw(st.floats(0.3, 1.5)) * depth
    channel = draw(st.booleans())
    scene = {
        "depth": depth, "resolution": res, "t_end": draw(st.floats(0.01, 1.0)),
        "output_interval": draw(st.floats(1e-6, 1.0)),
        "domain": {"x": [-wall, length + wall], "z": [-wall, top]},
        "wall": [{"name": "bed", "x": [-wall, length + wall], "z": [-wall, 0.0]}],
    }
    if draw(st.booleans()):
        scene["gravity"] = [draw(st.floats(-1.0, 1.0)), draw(st.floats(-20.0, 0.0))]
    if draw(st.booleans()):
        scene["c0"] = draw(st.one_of(st.just("auto"), st.floats(1.0, 200.0)))
    if not channel:
        scene["wall"] += [{"name": "left", "x": [-wall, 0.0], "z": [-wall, top]},
                          {"name": "right", "x": [length, length + wall], "z": [-wall, top]}]
    x1 = draw(st.floats(0.1, 1.0)) * length
    if draw(st.booleans()):
        fluid = {"x": [0.0, x1], "z": [0.0, h]}
    else:
        fluid = {"shape": "polygon", "points": [[0.0, 0.0], [x1, 0.0], [draw(st.floats(0.0, x1)), h]]}
    if draw(st.booleans()):
        fluid["velocity"] = [draw(st.floats(-2.0, 2.0)), draw(st.floats(-0.5, 0.5))]
    scene["fluid"] = [fluid]
    if channel and draw(st.booleans()):
        inflow = {"x": draw(st.sampled_from([0.0, -dx, 0.5 * x1])), "bed": 0.0,
                  "depth": draw(st.one_of(time_tables(0.0, 1.2 * depth), st.just("measured")))}
        inflow["discharge" if draw(st.booleans()) else "velocity"] = draw(time_tables(-0.1, 1.0))
        scene["inflow"] = inflow
    if channel and draw(st.booleans()):
        scene["outflow"] = {"x": draw(st.floats(-0.5, 1.2)) * length}
    for k in range(draw(st.integers(0, 2))):
        probe = {"name": f"p{k}", "type": draw(st.sampled_from(["gauge", "discharge", "profile", "pool", "nappe"]))}
        if draw(st.booleans()):
            probe["x"] = draw(st.floats(-0.5, 1.5)) * length
        if draw(st.booleans()):
            probe["z"] = [0.0, draw(st.floats(-0.5, 1.5)) * h]
        scene.setdefault("probe", []).append(probe)
    for _ in range(draw(st.integers(0, 2))):  # then spoil it
        path = draw(st.sampled_from(paths(scene)))
        if draw(st.integers(0, 4)) == 0:
            scene = mutate(scene, path, "remove")
        else:
            scene = mutate(scene, path, "replace", draw(values))
    return scene


@settings(max_examples=1000, deadline=None)
@given(generated_scenes())
def test_generated_scenes_validate_or_are_refused_naming_a_key(data):
    check_scene("generated", data)


# ---------------------------------------------------------------------------- --set values
SET_KEYS = ["depth", "resolution", "t_end", "output_interval", "series_interval", "courant", "c0", "rho0", "gravity",
            "datum_z", "wall_layers", "repulsion_coefficient", "nu", "figures", "domain.x", "domain.z", "domain",
            "effects.wall_repulsion", "hydrostatic_correction", "fluid[0].x", "fluid[0].z", "fluid[0].velocity",
            "fluid[0].surface", "fluid[0]", "fluid", "wall[0].x", "wall[2].z", "wall[1].remove_at",
            "stability.max_mach", "integrator", "inflow.x", "outflow.x"]
SET_TEXTS = ["nan", "inf", "-inf", "+inf", "[0,inf]", "[nan,1]", "[-0.2,inf]", "[0,0]", "1e400", "-1e400", "1e308",
             "-1", "0", "-0.0", "1e-320", "[]", "[1]", "[[1,2]]", "[1,2,3]", "{a=1}", "{x=[0,1]}", "true", '"auto"',
             "'str'", "=", "[", "9223372036854775807", "-9223372036854775808", "0x10", "1_000", "[0, -9.81]"]
set_values = st.one_of(st.sampled_from(SET_TEXTS), st.text(max_size=8).filter(lambda t: "\n" not in t and "\r" not in t))


@settings(max_examples=1000, deadline=None)
@given(key=st.sampled_from(SET_KEYS), text=set_values)
def test_set_values_validate_or_are_refused_naming_a_key(key, text):
    """apply_overrides (the --set of `weirsph run`) on the tank: accepted, or one SceneError."""
    _check_set(key, text)


def _check_set(key, text):
    base = load_scene("hydrostatic_tank")
    count("set", "tried")
    try:
        scene = apply_overrides(base, [f"{key}={text}"])
    except SceneError as e:
        assert_names_a_key(str(e), None)
        count("set", "refused")
        return
    count("set", "accepted")
    assert_round_trip(scene)
    if cells(scene) <= MAX_CELLS:
        try:
            compile_scene(scene)
        except SceneError as e:
            assert_names_a_key(str(e), None)


@settings(max_examples=200, deadline=None,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.function_scoped_fixture])
@given(scene=st.sampled_from(["hydrostatic_tank", "open_channel"]), key=st.sampled_from(SET_KEYS),
       text=set_values)
def test_cli_refuses_bad_set_with_exit_2_one_line_and_no_files(scene, key, text, capsys):
    """`weirsph run SCENE --out DIR --set KEY=VALUE` in process, for the values the validator
    refuses (the accepted ones would run): exit 2, one stderr line naming a key, no DIR."""
    _check_cli(scene, key, text, capsys)


def _check_cli(scene, key, text, capsys):
    from hypothesis import assume

    sets = ["t_end=0.001", f"{key}={text}"]  # a run, should one start, that ends at once
    try:
        apply_overrides(load_scene(scene), sets)
        refused = False
    except SceneError:
        refused = True
    assume(refused)
    count("cli", "tried")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        capsys.readouterr()
        code = cli.main(["run", scene, "--out", str(out), "--set", sets[0], "--set", sets[1], "--no-progress"])
        captured = capsys.readouterr()
        lines = captured.err.strip().splitlines()
        assert code == 2, captured.err
        assert len(lines) == 1 and lines[0].startswith("weirsph: error: "), captured.err
        assert_names_a_key(lines[0][len("weirsph: error: "):], None)
        assert "Traceback" not in captured.err and captured.out == ""
        assert not out.exists() and list(Path(tmp).iterdir()) == []
    count("cli", "refused, exit 2")


def test_properties_take_derandomize_and_the_database_from_the_profile():
    """Every property above runs with the derandomize and database settings of the profile
    tests/conftest.py loads (HYPOTHESIS_PROFILE, default "ci": derandomized, no database):
    its own @settings change examples, deadlines and health checks only, so a default run
    tries the same examples everywhere and a failure found in CI reproduces."""
    import os

    name = os.environ.get("HYPOTHESIS_PROFILE", "ci")
    profile = settings.get_profile(name)
    props = {k: v for k, v in globals().items() if k.startswith("test_") and hasattr(v, "hypothesis")}
    assert len(props) == 5, sorted(props)
    for k, t in props.items():
        own = t._hypothesis_internal_use_settings
        assert own.derandomize == profile.derandomize, k
        assert (own.database is None) == (profile.database is None), k
    if name == "ci":
        assert profile.derandomize and profile.database is None
        assert settings().derandomize  # the profile in force, which the long profile's settings inherit


# ---------------------------------------------------------------------------- the long profile
LONG = 3000  #: examples of each property in the long profile (the command line's: LONG/10)


@pytest.mark.slow
def test_long_profile_prints_its_counts(capsys):
    """The properties above with many more examples; prints what was tried (run with -s)."""
    global STEPS
    COUNTS.clear()
    STEPS = 3
    long = settings(max_examples=LONG, deadline=None, suppress_health_check=list(HealthCheck))
    long(given(mutations())(lambda case: _mutated(case, "mutated")))()
    long(given(name=st.sampled_from(BUILTINS), data=st.data())(
        lambda name, data: test_nonfinite_anywhere_is_refused_by_its_key.hypothesis.inner_test(name, data)))()
    long(given(generated_scenes())(lambda data: None if check_scene("generated", data) else None))()
    long(given(key=st.sampled_from(SET_KEYS), text=set_values)(_check_set))()
    cli_long = settings(max_examples=LONG // 10, deadline=None, suppress_health_check=list(HealthCheck))
    cli_long(given(scene=st.sampled_from(["hydrostatic_tank", "open_channel"]), key=st.sampled_from(SET_KEYS),
                   text=set_values)(lambda scene, key, text: _check_cli(scene, key, text, capsys)))()
    STEPS = 0
    lines = [f"scene properties, {prop}: " + ", ".join(f"{k} {v}" for k, v in c.items()) for prop, c in COUNTS.items()]
    with capsys.disabled():
        print("\n" + "\n".join(lines))
    # the non-finite property runs out of new examples (scenes x numbers x 3) before LONG
    assert all(COUNTS[p]["tried"] >= LONG for p in ("mutated", "generated", "set"))
    assert COUNTS["nonfinite"]["tried"] >= 500 and COUNTS["cli"]["tried"] >= LONG // 10
