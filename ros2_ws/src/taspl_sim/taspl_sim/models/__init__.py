"""MJCF models, generated from the same constants as the kinematics library.

`arm_xml()` is the iiwa 7 R800 body tree; `car_balance_xml(variant)` and
`object_pulling_xml(variant)` are the complete task scenes.
"""

from taspl_sim.models.iiwa import ARM_ACTUATOR_GAINS, arm_actuators_xml, arm_xml
from taspl_sim.models.scenes import car_balance_xml, object_pulling_xml

__all__ = [
    "ARM_ACTUATOR_GAINS",
    "arm_actuators_xml",
    "arm_xml",
    "car_balance_xml",
    "object_pulling_xml",
]
