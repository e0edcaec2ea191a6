# Source this: the ROS environment every run and test here uses.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( 20 + $$ % 30 ))}
# ROS logs go to a folder of this shell's own (named in AUV_DOCKING_ROSLOG), removed when
# the shell exits: an EXIT trap, after the shell's own EXIT trap if it has one (that one
# runs first, with the exit status). A ROS_LOG_DIR set beforehand is used as it is and kept.
if [ -z "${ROS_LOG_DIR:-}" ]; then
    export ROS_LOG_DIR=$(mktemp -d "${TMPDIR:-/tmp}/auv_docking_roslog.XXXXXX")
    AUV_DOCKING_ROSLOG=$ROS_LOG_DIR
    _auv_docking_trap=$(trap -p EXIT)  # trap -- 'COMMAND' EXIT, or nothing
    _auv_docking_trap=${_auv_docking_trap#trap -- }
    trap "${_auv_docking_trap:+eval ${_auv_docking_trap% EXIT}; }"'rm -rf "$AUV_DOCKING_ROSLOG"' EXIT
    unset _auv_docking_trap
fi
