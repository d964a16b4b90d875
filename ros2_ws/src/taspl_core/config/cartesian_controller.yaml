# cartesian_controller: StepCommand -> joint position command; see docs/teleop.md.
# Every parameter, its default and why: taspl_core.robot.step_gate.ControllerSettings
# (`cartesian_controller --help`). This file holds what a deployment changes; the
# task's workspace box and action set come from its one definition (a
# taspl_core.tasks plugin). lbr_fri_ros2_stack under its default namespace:
# joint_states_topic /lbr/joint_states, command_topic
# /lbr/forward_position_controller/commands.
cartesian_controller:
  ros__parameters:
    lockstep: true
