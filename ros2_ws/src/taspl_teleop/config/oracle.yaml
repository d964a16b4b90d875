# oracle: the simulated teacher; see docs/teleop.md and taspl_core/oracle_teacher.py.
oracle:
  ros__parameters:
    # auto: the taspl_sim task whose state names match the TaskState's
    # (car_balance: x, xdot, theta, thetadot; object_pulling: x_p, y_p, d, phi).
    # Or a task name, or module:function returning desired o minus o.
    expert: auto
    seed: 0
    # true: /taspl/state reliable + transient-local, as the tracker sends it in
    # lockstep (the learner waits for each answer); false: sensor-data QoS.
    lockstep: true
    # Feedback probability p0 * exp(-beta * t), t = states answered; and the
    # dead band as a fraction of each dim's e_o. p0 and beta as the library
    # teacher's (taspl_core.envs.run_config.TeacherConfig), after BD-COACH; `bench` on
    # the robot tasks reads these values too.
    p0: 0.8
    beta: 0.0005
    dead_band: 0.25
    # Only for a module:function expert: e_o per observed dim.
    custom_e_o: [0.05, 0.05]
    status_period_s: 1.0
