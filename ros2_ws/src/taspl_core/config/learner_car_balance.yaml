# learner for car_balance: s = [x, xdot, theta, thetadot].
# Scales measured from random exploration at 5 Hz (docs/robot-world.md).
learner:
  ros__parameters:
    task: car_balance
    state_scale: [0.4, 0.5, 0.15, 1.0]
    delta_scale: [0.01, 0.12, 0.03, 0.1]
    explore_steps: 2000
    explore_fit_updates: 3000
    fdm_layers: [64, 64]
    fdm_online_updates: 10  # 1 per step, as in the bench runs of docs/benchmarks.md
