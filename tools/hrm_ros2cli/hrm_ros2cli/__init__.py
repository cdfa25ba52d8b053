"""The subset of ros2cli that users rely on, for environments where ros2cli cannot be installed."""
