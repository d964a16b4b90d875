# A teacher's corrective feedback in the task space (thesis eq. 4-1):
# o_hat = o + h * e_o. header.stamp is the stamp of the TaskState it answers.
std_msgs/Header header
# One entry per observed dimension, each -1, 0 or +1.
int8[] h
# Who gave it: keyboard, joystick, oracle or replay.
string source
