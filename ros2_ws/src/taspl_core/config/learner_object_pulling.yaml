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
    # Beyond the thesis (docs/benchmarks.md, "What each setting buys on the puck", 10 seeds):
    # a string pulls the puck only towards the tool, so the IIDM turns it where o_des lies
    # (n(s, o_des)), looks two periods ahead (the string takes up slack), averages an
    # ensemble of five f's and, while f relearns, seeks the actions they disagree on.
    null_target: steer
    iidm_horizon: 2
    # The IIDM's w on [x_p, y_p, d, phi] (the task's, the expert's and the oracle's stay
    # (1, 1, 0.3, 0.01)): a slack string pulls nothing, so 1 cm of slack weighs as much
    # as 1 cm of the puck's position, and a whole radian of bearing as 5 cm. With the
    # task's w the tool swung the string round against a workspace bound while it hung
    # slack, and f, never seeing that pull, never learned it (benchmarks.md, "The IIDM's
    # weights on the puck"): within 0.12 m in 27 of 30 seeds taught and 27 of 30 reused
    # (with the task's w 22 and 15).
    iidm_weights: [1.0, 1.0, 1.0, 0.05]
    fdm_ensemble: 5
    disagreement_bonus: 1.0
    # f's error on the puck comes in bursts of a few ticks as the string goes taut: the
    # detector asks for a larger rise, for longer, than on the car; and f, relearning,
    # is judged over windows of 20 s, not 5 (benchmarks.md, "Noticing changed dynamics").
    change_drift: 1.0
    change_threshold: 30.0
    settle_window: 400
    # the baseline over a whole episode (40 s), not its first 10 s where the string still
    # lies slack and f's error is near nil
    change_warmup: 800
    # A detection relearns f from the current one: online from the taught f the long
    # string is relearned closer to the path than afresh from random steps (0.121 m
    # against 0.136-0.197 m, 10 seeds, benchmarks.md "Reuse with the long string"), and
    # a false alarm then costs online updates, not f ("Noticing changed dynamics").
    reset_dynamics_on_relearn: false
    # Once f relearns, the string is aimed at least as far as the tool has been seen from
    # the puck, and 1.5 cm further while f relearns: a string lengthened unannounced is
    # found by pulling until it is taut again (benchmarks.md, "Noticing changed dynamics").
    taut_from_data: true
    # And while executing, after 2 s of a puck that does not move, 1.5 cm further than seen
    # too: a string lengthened under a tool held at the old reach hangs slack, and f's error
    # shows it only once the tool pulls past that reach; in the taught world the probe takes
    # up a slack string. 10 seeds (benchmarks.md, "Noticing changed dynamics"): found within
    # 10 s in 8 (6 without), no false alarm in 5.2 h (1); 30 seeds ("A still puck"): taught
    # within 0.12 m in all 30 (27).
    taut_probe_still: 40
    # Only the tool steps the workspace leaves (nearly) whole: against the outer radius f,
    # which seldom saw the edge, predicts the whole step and its pull, the controller cuts
    # it, and the IIDM asked for the same step for good (benchmarks.md, "Only the steps the
    # robot can take").
    iidm_feasible: true
    # The string caps d: d held 1.5 cm past the largest of the detector's warm-up is a
    # longer string, found before f's error adds up ("Noticing changed dynamics").
    change_taut_margin: 0.015
