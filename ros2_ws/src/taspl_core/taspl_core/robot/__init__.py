"""The robot side without ROS: iiwa 7 R800 kinematics, DLS IK and the Cartesian step logic.

Public API (stable): `IiwaKinematics` (fk, jacobian), `DlsIk` (solve),
`Workspace` (clamp), `CartesianStepper` (reset, step, goto), and the
constants `JOINT_NAMES`, `JOINT_LIMITS`, `SPEED_LIMITS`, `NOMINAL_Q`.
"""

from taspl_core.robot.cartesian import CartesianStepper, StepResult, Workspace
from taspl_core.robot.iiwa import (
    JOINT_LIMITS,
    JOINT_NAMES,
    NOMINAL_Q,
    SPEED_LIMITS,
    TOOL_LENGTH,
    IiwaKinematics,
    Pose,
)
from taspl_core.robot.ik import DOWN, DlsIk, IkResult

__all__ = [
    "DOWN",
    "JOINT_LIMITS",
    "JOINT_NAMES",
    "NOMINAL_Q",
    "SPEED_LIMITS",
    "TOOL_LENGTH",
    "CartesianStepper",
    "DlsIk",
    "IiwaKinematics",
    "IkResult",
    "Pose",
    "StepResult",
    "Workspace",
]
