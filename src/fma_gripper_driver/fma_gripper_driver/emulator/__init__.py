"""A valve board in software, for users without hardware and for tests.

``board_model`` is what a board does (chambers, watchdog, over-pressure trip; also run
in-process by the ``sim`` backend), ``fake_board`` its serial and CAN front-ends (no I/O),
``runners`` puts those on a pty or a python-can bus, and ``fake_valve_board`` is the command
line. Nothing here imports rclpy: the emulator runs without ROS.
"""
