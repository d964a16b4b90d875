"""ROS 2 nodes of taspl_sim: thin wiring around the library."""
