# Preset for a KUKA iiwa driven by lbr_fri_ros2_stack, whose controllers live under the
# robot's namespace (/lbr by default). Give it to bringup after its own settings:
#   bringup --robot real --lockstep false --teacher joystick \
#     --params-file "$(ros2 pkg prefix taspl_core)/share/taspl_core/config/lbr_fri_ros2_stack.yaml"
# (pip set-up: ros2_ws/install/taspl_core/share/taspl_core/config/lbr_fri_ros2_stack.yaml).
cartesian_controller:
  ros__parameters:
    command_topic: /lbr/forward_position_controller/commands
    joint_states_topic: /lbr/joint_states
    # The stack's command guard rejects a command whose implied joint speed exceeds the
    # URDF limits after its own smoothing; 0.8 keeps 20 % headroom under it.
    speed_scale: 0.8
