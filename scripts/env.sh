# Source this: the ROS environment every run and test here uses.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( 20 + $$ % 30 ))}
# ROS logs go to a folder of this shell's own, removed when the shell exits (an EXIT
# trap, unless the shell has one already: then the folder is named in AUV_DOCKING_ROSLOG
# for it to remove). A ROS_LOG_DIR set beforehand is used as it is and kept.
if [ -z "${ROS_LOG_DIR:-}" ]; then
    export ROS_LOG_DIR=$(mktemp -d "${TMPDIR:-/tmp}/auv_docking_roslog.XXXXXX")
    AUV_DOCKING_ROSLOG=$ROS_LOG_DIR
    if ! trap | grep -q "EXIT"; then
        trap 'rm -rf "$AUV_DOCKING_ROSLOG"' EXIT
    fi
fi
