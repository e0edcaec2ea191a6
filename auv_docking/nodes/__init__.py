"""One thin rclpy node per file, each with its main()."""

import os as _os
import sys as _sys

if _os.path.basename(_sys.argv[0] if _sys.argv else '') in (
        'docking_controller', 'plant_simulator', 'usbl_simulator', 'usbl_driver'):
    from ..interrupt import defer_signals as _defer
    _defer()  # a signal during the imports before run_node: recorded (ros/run.py)
