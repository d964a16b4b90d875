# oracle for object_pulling: its episodes are long (800 states at 20 Hz) and the
# learner's 2000 exploration steps are answered too, so the feedback
# probability decays more slowly than for the car (beta 5e-4 in oracle.yaml).
oracle:
  ros__parameters:
    beta: 0.0001
