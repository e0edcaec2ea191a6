"""ament_flake8 over the package, as in every ament_python package (ROS's config, 99 cols)."""

from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parent.parent
PATHS = [str(ROOT / p) for p in ('auv_docking', 'test', 'setup.py')]
# In a fresh interpreter: flake8 forks a worker pool, and a fork of this test process
# (DDS threads of the node tests still alive) hung colcon test in CI at test_flake8.
RUN = ('import sys\n'
       'from ament_flake8.main import main_with_errors\n'
       'rc, errors = main_with_errors(argv=sys.argv[1:])\n'
       'print("\\n".join(errors))\n'
       'sys.exit(rc)\n')


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    """The package passes ament_flake8."""
    r = subprocess.run([sys.executable, '-c', RUN, *PATHS], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, f'code style errors / warnings:\n{r.stdout}\n{r.stderr}'
