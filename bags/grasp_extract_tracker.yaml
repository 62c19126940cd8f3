# snake_tracker parameters for bags/grasp_extract (and the grasp_extract scenario): the
# objects and their colour ranges, from fma_sim_camera's World.scenario.color_ranges().
#   track_bag bags/grasp_extract --params bags/grasp_extract_tracker.yaml -o /tmp/result
# Everything not named here keeps the defaults of config/snake_tracker.yaml.
snake_tracker:
  ros__parameters:
    objects: [finger1, finger2, bolt]
    finger1:
      color_range: [170, 90, 60, 10, 255, 255]    # red
    finger2:
      color_range: [102, 90, 60, 122, 255, 255]   # blue
    bolt:
      color_range: [14, 90, 60, 34, 255, 255]     # yellow
    image_transport: compressed   # the bag holds /camera/image_raw/compressed
