# learner for object_pulling: s = [x_p, y_p, d, phi].
# Scales from random exploration at 20 Hz (docs/robot-world.md).
learner:
  ros__parameters:
    task: object_pulling
    state_scale: [0.1, 0.1, 0.1, 1.0]
    delta_scale: [0.002, 0.002, 0.01, 0.05]
    explore_steps: 2000
    explore_fit_updates: 5000  # as many f updates as when f also learned during exploration
    fdm_layers: [64, 64]
    fdm_online_updates: 10  # every T = 10 transitions: one f update per transition
