# cartesian_controller: StepCommand -> joint position command; see docs/teleop.md.
cartesian_controller:
  ros__parameters:
    # The task's workspace box and action set come from its one definition
    # (taspl_sim registers its tasks as taspl_core.tasks plugins).
    task: car_balance
    variant: nominal
    # true: /joint_states reliable + transient-local, as the sim sends them in
    # lockstep (deterministic, nothing dropped); false: sensor-data QoS, for
    # the sim in realtime mode and real drivers (joint_state_broadcaster).
    lockstep: true
    joint_names: [lbr_A1, lbr_A2, lbr_A3, lbr_A4, lbr_A5, lbr_A6, lbr_A7]
    # Hz, as the rest of the graph (bringup passes the same value to every node).
    control_rate: 20.0
    speed_scale: 1.0
    # Watchdog: joint states or step commands older than this many control
    # periods (node clock; simulated time with use_sim_time) -> hold.
    stale_periods: 3.0
    resync_tolerance_rad: 0.05
    delta_tolerance_m: 0.000001
    step_topic: /taspl/step
    # lbr_fri_ros2_stack under its default namespace: /lbr/joint_states and
    # /lbr/forward_position_controller/commands.
    joint_states_topic: /joint_states
    command_topic: /forward_position_controller/commands
    target_topic: /cartesian_motion_controller/target_frame
    frame_id: world
    status_period_s: 0.5
