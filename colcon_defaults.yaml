# Workspace defaults for colcon (read from the directory colcon runs in).
build:
  base-paths: [src]
  # The tests import the installed packages; keep the install space per package.
  merge-install: false
test:
  base-paths: [src]
  event-handlers: [console_direct+]
  # grasp_testing's plugin gives each pytest run its own ROS_DOMAIN_ID, so packages may run
  # in parallel; keep to the two cores of the build machines.
  parallel-workers: 2
