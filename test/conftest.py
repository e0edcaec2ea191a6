"""Make the core tests import the package of this source tree."""

import os
from pathlib import Path
import sys

# The shared venv may hold an editable install of another checkout; the tests must
# exercise the auv_docking next to them, whatever directory pytest is started from.
ROOT = str(Path(__file__).resolve().parent.parent)
if sys.path[0] != ROOT:
    sys.path.insert(0, ROOT)

# Property tests: the same examples on every run (CI stays reproducible; a failure seen
# once is seen again) and no example database written into the tree.
# HYPOTHESIS_PROFILE=explore draws new random examples, to look for bugs on purpose.
try:
    from hypothesis import settings
except ImportError:  # pragma: no cover
    settings = None
if settings is not None:
    settings.register_profile('ci', derandomize=True, database=None)
    settings.register_profile('explore', derandomize=False)
    # test/benchmarks/mutation.py: a failing example ends the test at once (no shrinking);
    # tests whose examples scale with the profile's max_examples run fewer
    from hypothesis import Phase
    # and no deadline (a slow example under load is not a failure the mutant caused)
    settings.register_profile('mutation', derandomize=True, database=None, max_examples=30,
                              deadline=None,
                              phases=[Phase.explicit, Phase.reuse, Phase.generate],
                              report_multiple_bugs=False)
    settings.load_profile(os.environ.get('HYPOTHESIS_PROFILE', 'ci'))
