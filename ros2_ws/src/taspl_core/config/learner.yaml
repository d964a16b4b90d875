# learner: settings shared by every task. The defaults of the learning
# hyper-parameters live in taspl_core.agent.AgentConfig; this file and
# learner_<task>.yaml hold only what a deployment changes.
learner:
  ros__parameters:
    reset_service: /sim/reset
    teacher_timeout: 0.5
    correction_max_age: 0.2
    checkpoint_dir: checkpoints
