"""The ROS graph as data and how it runs: the node description that bringup and the launch
file read, the supervisor, the YAML defaults loader, the demo story and its report."""
