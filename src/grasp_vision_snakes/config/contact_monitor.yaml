# Defaults of the contact_monitor node: the simulator's touch scenario.
#   ros2 run grasp_vision_snakes contact_monitor --ros-args --params-file \
#     install/grasp_vision_snakes/share/grasp_vision_snakes/config/contact_monitor.yaml
# Without objects and pairs (no parameters at all) it measures every pair of the objects
# whose snakes/<object> topics are published, discovered every discovery_period_s.
contact_monitor:
  ros__parameters:
    objects: [finger1, block]
    pairs: []        # "a|b" strings; empty: every pair of objects
    discovery_period_s: 1.0     # only without objects and pairs
    max_polygon_points: 2000    # bigger snakes/<object> polygons are dropped unread
