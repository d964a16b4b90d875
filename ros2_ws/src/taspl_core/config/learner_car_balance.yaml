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
    # pi_o: 20 batch updates every T = 10 taught steps, not the thesis's 5. A taught car
    # episode ends once the car is centred, so the graph's 14 episodes teach for 100-260 ticks
    # (30-70 corrections): with 5, pi_o stays underfit near the centre and 2 of seeds 0-9 and
    # 3 of 10-19 fail starts (teach_offline); with 20 every start of all 20 seeds is
    # centred (benchmarks.md, "The car in one process").
    policy_batch_updates: 20
    # The change detector (benchmarks.md, "Noticing changed dynamics", 10 seeds): f errs
    # on x about five times more than on theta, so each dim's error is taken in units of its own
    # baseline size (a moved pivot shows on theta); a tick's evidence is capped at 6 sds,
    # so the push's first few wild ticks are enough; and 30 of evidence, not 20, so a run
    # of starts the warm-up did not see raises no alarm. With pi_o taught as above, seeds
    # 0-19: push found within 2.4 s and the moved pivot within 6.2 s in every seed, 1 false
    # alarm in 10.6 h (seed 9: f biased on pi_o's own states; teach_fit_updates 5000 with
    # change_drift 0.75 raises none, but costs the graph's short teaching 2 of 20 seeds).
    change_per_dim: true
    change_clip: 6.0
    change_threshold: 30.0
    # f relearned after a detected change executes once a 300-tick window (60 s) of its error
    # no longer falls: with 100, two of 20 seeds came back from the moved pivot with an f
    # that held the car on the end stop; with 300 every episode after is centred.
    settle_window: 300
