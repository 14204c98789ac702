"""The ament_python convention of DESIGN.md: flake8 at 99 columns (setup.cfg) over every Python
file of the package, its adapters, launch files, tests and studies, with no finding."""
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CHECKED = ("flame_sim", "msg_adapters", "launch_scripts", "tests", "bench", "setup.py")


def test_flake8_finds_nothing():
    res = subprocess.run([sys.executable, "-m", "flake8", *CHECKED], cwd=REPO,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and not res.stdout.strip(), res.stdout + res.stderr
