# One end-effector step chosen by the learner.
# `action` for a continuous step (the task's continuous steps, learner iidm cem): delta is
# the step itself, checked against the task's box of steps.
uint32 CONTINUOUS=4294967295
std_msgs/Header header
# Index into the task's action set, or CONTINUOUS.
uint32 action
# The end-effector displacement (m, frame world) that this action means.
geometry_msgs/Vector3 delta
