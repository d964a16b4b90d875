# tracker: mocap poses -> TaskState at control rate; see docs/robot-world.md.
tracker:
  ros__parameters:
    task: car_balance
    variant: nominal
    control_period_s: 0.05
    mocap_namespace: /mocap
    velocity_filter_tau_s: 0.01  # first-order low-pass on finite differences; 0 = raw differences
    max_gap_s: 0.25              # a longer gap between frames restarts the velocity estimate
    noise_std: [0.0]             # per state dim, added to the measured dims; [0.0] = none
    noise_seed: 0
    sync_tolerance_s: 0.004      # the most one frame's bodies' stamps differ (vrpn_mocap stamps each body itself)
    status_period_s: 1.0         # wall seconds between /diagnostics (frames, drops, missing bodies)
    reliable: true               # true: reliable QoS (lockstep); false: sensor-data QoS (real mocap)
    state_topic: /taspl/state
    base_in_mocap: [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]  # robot base in the mocap world: x y z qw qx qy qz
    mocap_frame: world
    base_frame: lbr_link_0
