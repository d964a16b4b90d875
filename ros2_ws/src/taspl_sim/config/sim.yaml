# sim: the MuJoCo world on ROS; see docs/robot-world.md.
sim:
  ros__parameters:
    task: car_balance            # car_balance | object_pulling
    variant: nominal             # car_balance: nominal | push | pivot_moved; object_pulling: nominal | long_string
    mode: lockstep               # lockstep: one control period per joint command; realtime: wall clock
    real_time_factor: 1.0        # realtime mode: simulated seconds per wall-clock second
    control_period_s: 0.05
    mocap_rate_hz: 100.0         # poses and joint states, in simulated time
    mocap_namespace: /mocap      # /mocap/<body>/pose; /vrpn_mocap to mimic vrpn_mocap exactly
    seed: 0                      # the start of the first episode; reset with seed < 0 continues this stream
    reset_gap_s: 1.0             # simulated time skipped at a reset, so trackers restart their filters
    episode_s: 0.0               # 0: the task's own episode length (car 50 s, puck 40 s)
    viewer: false                # open the MuJoCo viewer (needs a display)
    viewer_overlay: true         # in it: o_des, the last correction, the puck's path, the status
    command_topic: /forward_position_controller/commands
    trusted_publishers: [cartesian_controller]  # '*' for any; see docs/safety.md
    idle_republish_s: 1.0        # lockstep: repeat joint states and /clock while no command comes
