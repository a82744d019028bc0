"""meson.build installs every file of the Python package: each ``.py`` and ``.toml`` file
under python/weirsph is named in a ``py.install_sources`` list whose ``subdir`` is the
file's own package directory, and every file named there exists.  A module left out of
meson.build is missing from a wheel, and from an editable install's package listing too
(``pkgutil.iter_modules``, which is how weirsph.effects finds its modules)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "python" / "weirsph"
#: the kinds of file the package holds: modules and the built-in scenes
SUFFIXES = (".py", ".toml")


def installed(text: str) -> dict[str, str]:
    """Source path -> install subdir of every quoted file in meson.build's install_sources calls."""
    out = {}
    for call in re.finditer(r"py\.install_sources\((.*?)\)\s*$", text, flags=re.S | re.M):
        body = re.sub(r"#.*", "", call.group(1))
        subdir = re.search(r"subdir\s*:\s*'([^']*)'", body)
        assert subdir, f"install_sources without a subdir: {call.group(0)[:80]}"
        for path in re.findall(r"'([^']*)'", body[: subdir.start()]):
            out[path] = subdir.group(1)
    return out


def package_files() -> set[str]:
    return {p.relative_to(ROOT).as_posix() for p in PACKAGE.rglob("*")
            if p.is_file() and p.suffix in SUFFIXES and "__pycache__" not in p.parts}


def test_meson_build_installs_every_package_file_in_its_directory():
    listed = installed((ROOT / "meson.build").read_text(encoding="utf-8"))
    ours = {path: subdir for path, subdir in listed.items() if path.startswith("python/")}
    missing = sorted(package_files() - set(ours))
    assert not missing, f"files of the package missing from meson.build's install_sources: {missing}"
    absent = sorted(path for path in ours if not (ROOT / path).is_file())
    assert not absent, f"meson.build installs files that do not exist: {absent}"
    misplaced = {path: subdir for path, subdir in ours.items()
                 if subdir != Path(path).parent.relative_to("python").as_posix()}
    assert not misplaced, f"meson.build installs files into another package directory: {misplaced}"


def test_the_parser_sees_a_missing_file():
    """The check itself: a file left out of a list is found, a commented-out line does not count."""
    text = ("py.install_sources(\n  'python/weirsph/a.py',\n  # 'python/weirsph/b.py',\n  subdir: 'weirsph',\n)\n"
            "py.install_sources(target_py, subdir: 'weirsph')\n")
    assert installed(text) == {"python/weirsph/a.py": "weirsph"}
    assert "python/weirsph/effects/base.py" in package_files()
