"""Test harness of the visual grasping workspace.

Two ways to test a node, both cleaned up even when a test fails:

* :class:`~grasp_testing.graph.RosTestGraph`: nodes spun in-process, in their own
  ``rclpy`` context, by a background executor (fixture ``ros_graph``).
* :class:`~grasp_testing.processes.NodeProcess`: an installed executable
  (``install/<pkg>/lib/<pkg>/<exe>``, what ``ros2 run`` starts) run as a subprocess with
  parameters (fixture ``node_processes``).

The pytest plugin (:mod:`grasp_testing.pytest_plugin`) is registered as a ``pytest11``
entry point, so every pytest run in a sourced workspace gets the fixtures, a private
``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.
"""
