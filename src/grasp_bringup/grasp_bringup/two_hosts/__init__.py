"""The graph split over two hosts, and a test bed of two hosts on one machine.

* :mod:`~grasp_bringup.two_hosts.split`: which node runs on which host, and the DDS
  environment of each (no ROS);
* :mod:`~grasp_bringup.two_hosts.netns`: two network namespaces joined by a veth pair, the
  "robot" and the "workstation", optionally through :mod:`link_emulator` (no ROS);
* :mod:`~grasp_bringup.two_hosts.link_emulator`: delay and loss on the link where the kernel
  has no ``netem`` (no ROS);
* :mod:`~grasp_bringup.two_hosts.probe`: the robot side's observer (a ROS process);
* :mod:`~grasp_bringup.two_hosts.bed`: one run of the graph across the two namespaces, as
  ``bench/two_hosts.py`` and the test start it.

See docs/deployment.md.
"""
