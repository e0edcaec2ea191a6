"""Command-line tools (console scripts) of auv_docking."""

import os
import sys

if os.path.basename(sys.argv[0] if sys.argv else '').startswith('docking_'):
    from ..interrupt import defer_signals
    defer_signals()  # a signal during the imports before main(): see interrupt.py
