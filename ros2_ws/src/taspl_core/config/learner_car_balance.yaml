# learner for car_balance: s = [x, xdot, theta, thetadot].
# Scales measured from random exploration at 5 Hz (docs/robot-world.md).
learner:
  ros__parameters:
    task: car_balance
    state_scale: [0.4, 0.5, 0.15, 1.0]
    delta_scale: [0.01, 0.12, 0.03, 0.1]
    explore_steps: 2000
    explore_fit_updates: 5000  # as many f updates as when f also learned during exploration
    fdm_layers: [64, 64]
    fdm_online_updates: 10  # every T = 10 transitions: one f update per transition
