std_msgs/Header header
# explore, teach, execute or relearn_dynamics.
string mode
uint32 episode
uint32 step
float64 episode_return
# Corrections per step over the current episode.
float64 feedback_rate
# Corrections per step over the last feedback_window ticks, across episodes: the curve a
# teacher watches fall.
float64 recent_feedback_rate
float64 fdm_loss
float64 policy_loss
# Inputs rejected so far (bad corrections, bad states, stale streams, ...).
uint32 rejected
# Steps and applied corrections of the current episode (step above counts all of them).
uint32 episode_step
uint32 episode_corrections
# True while ~/pause holds the learner: no step is sent and nothing is learned.
bool paused
