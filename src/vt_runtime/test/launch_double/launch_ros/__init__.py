"""Test double of the ``launch_ros`` subset that ``graph.launch.py`` uses (ros2/launch_ros, jazzy)."""
