#!/usr/bin/env bash
# Prove the package builds and tests as a ROS package: colcon build, colcon test, and
# the installed lib/auv_docking/docking_controller starting and stopping cleanly.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD
ws=$(mktemp -d /tmp/auv_docking_ws.XXXXXX)
# removed on exit; AUV_DOCKING_KEEP_WS=1 keeps it to look into
[ -n "${AUV_DOCKING_KEEP_WS:-}" ] || trap 'rm -rf "$ws"' EXIT
mkdir -p "$ws/src"
ln -s "$repo" "$ws/src/auv_docking"
source .venv/bin/activate
cd "$ws"
colcon build --packages-select auv_docking
if ! colcon test --packages-select auv_docking --return-code-on-test-failure \
    --event-handlers console_direct- ${COLCON_PYTEST_ARGS:+--pytest-args $COLCON_PYTEST_ARGS}; then
  colcon test-result --verbose | tail -n 60  # which tests failed, before the workspace goes
  exit 1
fi
colcon test-result --verbose | tail -n 3
exe=install/auv_docking/lib/auv_docking/docking_controller
test -x "$exe"
python "$repo/scripts/smoke_node.py" "$exe" "$repo/config/paper.yaml"
echo "colcon check: ok"
