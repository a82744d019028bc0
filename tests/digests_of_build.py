"""The regression digests (``tests/test_regression.py --check``) of the weirsph installed in
a directory, not of the development install: ``python tests/digests_of_build.py SITE``, SITE
a ``pip install --target`` directory (``scripts/check_targets.sh`` builds one per meson
``cpu`` target).  Exit status 1 if a digest differs from the committed table."""

import runpy
import sys
from pathlib import Path

site = Path(sys.argv[1]).resolve()
# the development install's editable finder answers for weirsph before sys.path is searched
sys.meta_path[:] = [f for f in sys.meta_path if type(f).__name__ != "MesonpyMetaFinder"]
sys.path.insert(0, str(site))
import weirsph  # noqa: E402
from weirsph import _target  # noqa: E402

if not Path(weirsph.__file__).resolve().is_relative_to(site):
    sys.exit(f"weirsph was imported from {weirsph.__file__}, not from {site}")
print(f"weirsph from {site}: core built for -march={_target.TARGET}", flush=True)
sys.argv = [str(Path(__file__).with_name("test_regression.py")), "--check"]
runpy.run_path(sys.argv[0], run_name="__main__")
