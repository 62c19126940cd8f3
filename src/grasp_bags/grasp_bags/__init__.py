"""rosbag2 bags without ros2cli.

:mod:`~grasp_bags.reader` (:class:`BagReader`: whatever bags users bring),
:mod:`~grasp_bags.writer` (:class:`BagWriter`: rosbag2 MCAP directories as ``ros2 bag
record`` writes them), :mod:`~grasp_bags.records` (topics, raw messages, :class:`BagError`),
:mod:`~grasp_bags.qos` and :mod:`~grasp_bags.definitions` are free of rclpy;
:mod:`~grasp_bags.rclpy_qos`, :mod:`~grasp_bags.message_types` and the executables
``bag_play`` and ``bag_record`` are the ROS shell.
"""
