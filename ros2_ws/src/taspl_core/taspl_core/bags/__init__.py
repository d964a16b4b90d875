"""rosbag2 (MCAP) I/O through rosbags, and retraining the agent from recorded bags."""
