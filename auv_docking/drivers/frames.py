"""
Frame conversions for USBL fixes: device or world axes -> REP-103 base_link.

Conventions (REP-103 / REP-105):

- base_link is FLU: x forward, y left, z up.
- World axes are ENU: x east, y north, z up.
- ``yaw`` is the ENU yaw of base_link: 0 when x points east, positive
  counter-clockwise seen from above. A compass heading ``psi_c`` (0 at north,
  positive clockwise, as NMEA HDT and most USBL/INS outputs) converts as
  ``yaw = pi/2 - psi_c``, see ``compass_heading_to_yaw``.
- Attitudes are intrinsic z-y'-x'' (yaw, pitch, roll):
  ``R = Rz(yaw) Ry(pitch) Rx(roll)`` maps body coordinates to parent coordinates.

Device frames are documented by the parsers: ``psimssb.py`` (HiPAP vessel frame
rotated into FLU order) and ``usbllong.py`` (EvoLogics device X/Y/Z, right-handed,
z up). The 3-D attitude helpers live here; the planar geometry (S(), rotations,
``wrap_angle``) is ``core/geometry.py``'s.
"""

from dataclasses import dataclass, field
import math

from auv_docking.core.geometry import wrap_angle
from auv_docking.drivers.fix import UsblFix
import numpy as np


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Return R = Rz(yaw) Ry(pitch) Rx(roll), shape (3, 3); angles [rad]."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def compass_heading_to_yaw(heading: float) -> float:
    """Convert a compass heading [rad] (0 north, clockwise) to ENU yaw [rad], wrapped."""
    return wrap_angle(math.pi / 2.0 - heading)


@dataclass(frozen=True)
class Mounting:
    """
    Pose of the USBL device frame in base_link.

    ``lever_arm`` [m] is the device origin (acoustic centre) in base_link (FLU);
    ``roll``, ``pitch``, ``yaw`` [rad], each in (-pi, pi], rotate device axes into
    base_link axes: p_base = lever_arm + Rz(yaw) Ry(pitch) Rx(roll) p_device.
    Example: a device whose x axis points to the vehicle's left has yaw = +pi/2.
    """

    lever_arm: tuple = (0.0, 0.0, 0.0)  # [m]
    roll: float = 0.0  # [rad]
    pitch: float = 0.0  # [rad]
    yaw: float = 0.0  # [rad]
    rotation: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        """Validate every field, naming the bad one, and cache the rotation."""
        arm = tuple(self.lever_arm)
        if len(arm) != 3:
            raise ValueError(f'lever_arm must have 3 elements [m], got {len(arm)}')
        for i, v in enumerate(arm):
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f'lever_arm[{i}] must be a finite number [m], got {v!r}')
        for name in ('roll', 'pitch', 'yaw'):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f'{name} must be a finite number [rad], got {v!r}')
            if not -math.pi < v <= math.pi:
                raise ValueError(f'{name} must be in (-pi, pi] [rad], got {v}')
        object.__setattr__(self, 'lever_arm', tuple(float(v) for v in arm))
        rot = rpy_matrix(self.roll, self.pitch, self.yaw)
        rot.setflags(write=False)
        object.__setattr__(self, 'rotation', rot)


def device_to_base_link(p_device: np.ndarray, mounting: Mounting) -> np.ndarray:
    """Map a device-frame position [m] to base_link (FLU) [m] through the mounting."""
    p = np.asarray(p_device, dtype=float)
    return np.asarray(mounting.lever_arm) + mounting.rotation @ p


def world_to_base_link(p_world: np.ndarray, yaw: float, mounting: Mounting,
                       roll: float = 0.0, pitch: float = 0.0) -> np.ndarray:
    """
    Map a world-axes vector from the device to the target into base_link [m].

    ``p_world`` [m] has ENU axes (the only world frame of a UsblFix) and its origin at
    the device. ``yaw``, ``roll``, ``pitch`` [rad] are the vehicle attitude
    in ENU (yaw CCW from east; use ``compass_heading_to_yaw`` for a compass heading).
    The device rotation in ``mounting`` is not used (the device already removed its
    own attitude); its lever arm is: p_base = lever_arm + R(roll, pitch, yaw)^T p.
    """
    r_wb = rpy_matrix(roll, pitch, yaw)
    return np.asarray(mounting.lever_arm) + r_wb.T @ np.asarray(p_world, dtype=float)


def fix_to_base_link(fix: UsblFix, mounting: Mounting, yaw: float = None,
                     roll: float = 0.0, pitch: float = 0.0) -> np.ndarray:
    """Return the fix's target position in base_link [m]; world fixes need ``yaw`` [rad]."""
    if fix.frame == 'device_body':
        return device_to_base_link(fix.position_device, mounting)
    if yaw is None:
        raise ValueError(f'yaw [rad, ENU] is required to convert a {fix.frame!r} fix')
    return world_to_base_link(fix.position_device, yaw, mounting, roll, pitch)
