"""Test double of the ROS 2 Jazzy interface package of the same name (see _rosidl_double)."""
