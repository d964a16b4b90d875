# learner: settings shared by every task. The defaults of the learning
# hyper-parameters live in taspl_core.method.settings.AgentConfig; this file and
# learner_<task>.yaml hold only what a deployment changes.
learner:
  ros__parameters:
    reset_service: /sim/reset
    # Lockstep: the oracle answers every state; waiting long only matters if it died.
    teacher_timeout: 5.0
    checkpoint_dir: checkpoints
