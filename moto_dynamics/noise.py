"""
The sensor noise levels (no numba, no plant): :class:`NoiseConfig`.

Kept apart from :mod:`moto_dynamics.sensors` (which re-exports it) so that what only needs
the levels, e.g. the nodes' parameter tables, does not load the plant's compiled code.
"""

from dataclasses import dataclass, field, fields
import math

import numpy as np

from .units import deg_to_rad

__all__ = ['NoiseConfig']


def _sigma(default: float, unit: str, doc: str):
    """Return a dataclass field with the unit and meaning of a noise level."""
    return field(default=default, metadata={'unit': unit, 'doc': doc})


@dataclass(frozen=True)
class NoiseConfig:
    """Standard deviations of the white sensor noise, SI (defaults: Yi and Zhang, Sec. 5.4)."""

    velocity: float = _sigma(0.02, 'm/s', '/odom twist linear x and y')
    acceleration: float = _sigma(0.005, 'm/s^2', '/imu/data specific force, each axis')
    roll: float = _sigma(deg_to_rad(0.3), 'rad', '/imu/data roll (0.3 deg)')
    yaw: float = _sigma(deg_to_rad(0.6), 'rad', '/imu/data and /odom yaw (0.6 deg)')
    angular_velocity: float = _sigma(0.0, 'rad/s', '/imu/data angular velocity, each axis')
    yaw_rate: float = _sigma(0.0, 'rad/s', '/odom twist angular z')
    position: float = _sigma(0.0, 'm', '/odom position x and y')
    steer: float = _sigma(0.0, 'rad', '/joint_states steering position')
    steer_rate: float = _sigma(0.0, 'rad/s', '/joint_states steering velocity')
    wheel_speed: float = _sigma(0.0, 'rad/s', '/joint_states wheel velocities')

    def __post_init__(self):
        """Check that every level is a finite, non-negative number."""
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise ValueError(f'noise {f.name}: expected a number, got {type(v).__name__}')
            v = float(v)
            if not math.isfinite(v) or v < 0.0:
                raise ValueError(f'noise {f.name}: {v} [{f.metadata["unit"]}] must be finite '
                                 'and >= 0')
            object.__setattr__(self, f.name, v)

    @classmethod
    def noiseless(cls) -> 'NoiseConfig':
        """Return a configuration with every level zero."""
        return cls(**{f.name: 0.0 for f in fields(cls)})
