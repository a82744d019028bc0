"""The README's driver script runs as written and prints what it promises."""

import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_driver_script_runs(tmp_path):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)
    assert blocks, "README has no python block"
    script = tmp_path / "driver.py"
    script.write_text(blocks[0], encoding="utf-8")
    out = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600,
        env={"OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"},
    )
    assert out.returncode == 0, out.stderr
    m = re.search(r"E_pot drift at t\* = ([0-9.]+): ([-+0-9.]+) %", out.stdout)
    assert m, out.stdout
    assert abs(float(m.group(1)) - 4.43) < 0.051  # t = 1 s is t* = sqrt(9.81/0.5) = 4.43, printed to 0.1
    assert abs(float(m.group(2))) < 0.05        # the corrected tank stays put
    assert (tmp_path / "runs" / "tank30" / "run.h5").is_file()
