"""Magnetic tactile sensors: MLX90393 units, force models and a synthetic sensor.

* :class:`TactileModel` -- field (uT) -> force (N) model with save / load.
* :class:`DipoleTactileSensor`, :func:`press_sequence` -- synthetic sensor data
  from a point-dipole magnet in a linear-elastic hemisphere (not the fitting model).
* :class:`ContactSignals` -- forces -> contact gate -> normalized signals -> contact vector.
* :func:`block_split`, :func:`select_hyperparameters` -- honest held-out selection.
"""

from snake._core import (
    TACTILE_MAX_ORDER,
    ContactGate,
    Mlx90393Config,
    TactileConditioning,
    TactileForceModel,
    tactile_basis,
    tactile_basis_size,
)
from snake.tactile.contact_signals import CONTACT_OFF_FORCE, CONTACT_ON_FORCE, ContactSignals
from snake.tactile.dipole import (
    DipoleTactileSensor,
    default_sensor_config,
    design_field_envelope,
    press_sequence,
)
from snake.tactile.model import TactileModel
from snake.tactile.selection import block_split, full_scale, relative_rmse, select_hyperparameters

__all__ = [
    "CONTACT_OFF_FORCE",
    "CONTACT_ON_FORCE",
    "TACTILE_MAX_ORDER",
    "ContactGate",
    "ContactSignals",
    "DipoleTactileSensor",
    "Mlx90393Config",
    "TactileConditioning",
    "TactileForceModel",
    "TactileModel",
    "block_split",
    "default_sensor_config",
    "design_field_envelope",
    "full_scale",
    "press_sequence",
    "relative_rmse",
    "select_hyperparameters",
    "tactile_basis",
    "tactile_basis_size",
]
