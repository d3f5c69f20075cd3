"""snake: the open software stack for a contact-aware soft snake robot.

The compiled core (:mod:`snake._core`) holds the one implementation of the
Matsuoka CPG network and the contact reflexes; this package re-exports it. Importing it
registers the Gymnasium ids ``snake/...-v0`` (:mod:`snake.registration`; no PyBullet import).
"""

import snake.registration  # noqa: F401  (registers the Gymnasium ids)
from snake._core import (
    NUM_BODIES,
    NUM_LINKS,
    SENSORS_PER_SIDE,
    ContactGate,
    MatsuokaBatch,
    MatsuokaNetwork,
    MatsuokaParams,
    PlanarSnakeKernel,
    __version__,
    contact_triggered,
    contact_vector,
    decode_regulator_action,
    default_coupling,
    encode_regulator_action,
    head_leading_coupling,
    link_contact_triggered,
    local_reflex,
    normalize_force,
    regulator_action_size,
    regulator_feedback,
    regulator_gate,
)
from snake.tactile import (
    TACTILE_MAX_ORDER,
    DipoleTactileSensor,
    Mlx90393Config,
    TactileConditioning,
    TactileForceModel,
    TactileModel,
    tactile_basis,
    tactile_basis_size,
)

__all__ = [
    "NUM_BODIES",
    "NUM_LINKS",
    "SENSORS_PER_SIDE",
    "TACTILE_MAX_ORDER",
    "ContactGate",
    "DipoleTactileSensor",
    "MatsuokaBatch",
    "MatsuokaNetwork",
    "MatsuokaParams",
    "Mlx90393Config",
    "PlanarSnakeKernel",
    "TactileConditioning",
    "TactileForceModel",
    "TactileModel",
    "__version__",
    "contact_triggered",
    "contact_vector",
    "decode_regulator_action",
    "default_coupling",
    "encode_regulator_action",
    "head_leading_coupling",
    "link_contact_triggered",
    "local_reflex",
    "normalize_force",
    "regulator_action_size",
    "regulator_feedback",
    "regulator_gate",
    "tactile_basis",
    "tactile_basis_size",
]
