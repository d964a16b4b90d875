"""The robot tasks without ROS: definitions, variants, experts, world and Gymnasium envs.

Importing this package registers `taspl/CarBalance-v0` and `taspl/ObjectPulling-v0`.
"""

from taspl_sim.tasks.env import ENV_IDS, CarBalanceEnv, ObjectPullingEnv, RobotTaskEnv, register
from taspl_sim.tasks.registry import TASKS, VARIANTS, make_task

register()

__all__ = [
    "ENV_IDS",
    "TASKS",
    "VARIANTS",
    "CarBalanceEnv",
    "ObjectPullingEnv",
    "RobotTaskEnv",
    "make_task",
    "register",
]
