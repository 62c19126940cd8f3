# snake_tracker parameters for bags/touch (and the touch scenario): the objects and their
# colour ranges, from fma_sim_camera's World.scenario.color_ranges() (the same as the
# installed defaults of grasp_vision_snakes/config/snake_tracker.yaml).
#   track_bag bags/touch --params bags/touch_tracker.yaml -o /tmp/result
snake_tracker:
  ros__parameters:
    objects: [finger1, block]
    finger1:
      color_range: [170, 90, 60, 10, 255, 255]    # red
    block:
      color_range: [55, 90, 60, 75, 255, 255]     # green
