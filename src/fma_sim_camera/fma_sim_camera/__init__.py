"""Simulated FMA gripper world and camera node (simulator, V4L2 device or video file source)."""
