# One discrete end-effector step chosen by the learner.
std_msgs/Header header
# Index into the task's action set.
uint32 action
# The end-effector displacement (m, frame world) that this action means.
geometry_msgs/Vector3 delta
