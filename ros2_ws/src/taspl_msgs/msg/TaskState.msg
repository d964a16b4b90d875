# The full task state s as the tracker estimates it.
std_msgs/Header header
float64[] s
# Name of each entry of s, e.g. [x, xdot, theta, thetadot].
string[] names
# Indices into s of the observed (task-space) dimensions o.
uint8[] observed
# Unit of each entry of s (m, m/s, rad, ...), for what a person reads; empty if unknown.
string[] units
