# Defaults of the snake_tracker node: the simulator's touch scenario (fma_sim_camera).
#   ros2 run grasp_vision_snakes snake_tracker --ros-args --params-file snake_tracker.yaml
# Weights and thresholds can be changed at run time (ros2 param set /snake_tracker gamma 1.5).
snake_tracker:
  ros__parameters:
    objects: [finger1, block]
    niceness: -10             # asked for at start: below 0, ahead of other work (0: as started)
    realtime_priority: 0      # SCHED_FIFO 1-99, opt-in: every process of the graph or none
    # Per object: polygon (pixels on the first frame, flat [x0, y0, x1, y1, ...], either
    # winding) and/or color_range (OpenCV HSV: [h_lo, s_lo, v_lo, h_hi, s_hi, v_hi], H 0..179,
    # S and V 0..255; h_lo > h_hi wraps through red). Without a polygon the snake starts on
    # the largest region of the colour; without a colour range it is learned inside the
    # polygon.
    # And appearance, the object model:
    #   histogram  colour histograms of the object and of its surroundings, learned on the
    #              first frame, with the object's motion measured in the image: for real
    #              scenes, where the object's colours also occur in the background
    #   hsv_box    the paper's model, one HSV box: uniformly coloured objects (the simulator)
    #   auto       (default) hsv_box when color_range is given, else histogram
    finger1:
      color_range: [170, 90, 60, 10, 255, 255]   # red
      appearance: auto
    block:
      color_range: [55, 90, 60, 75, 255, 255]    # green
      appearance: auto
    image_transport: raw          # or compressed (camera/image_raw/compressed)
    publish_debug_image: true     # only drawn while someone subscribes
    publish_contacts: false       # true: publish contacts too (then no contact_monitor)
    pairs: []                     # with publish_contacts: "a|b" pairs; [] = every pair
    max_polygon_points: 2000      # bigger <object>.polygon / snakes/<object>/init: refused
    # The paper's snake (section IV-C)
    alpha: 1.0                    # continuity
    beta: 1.0                     # curvature
    gamma: 1.1                    # image (edge strength)
    delta: 1.0                    # balloon
    window: 5                     # 5 x 5 search window
    balloon_threshold: 0.9        # epsilon
    max_iterations: 20
    # Normalisation and stopping (docs/snake_algorithm.md)
    min_energy_gain: 0.05
    continuity_floor: 1.0
    curvature_floor: 0.5
    image_floor: 20.0
    # Beyond the paper
    corner_relaxation: true
    corner_curvature: 1.0
    corner_edge: 60.0
    min_spacing: 0.5
    max_turn_degrees: 120.0
    # What runs the greedy fit: numba (compiled, warmed up at start-up), numpy (the
    # reference), or auto (numba if it imports and compiles, else numpy): the same snakes.
    kernel: auto
    search_margin_px: 24
    edge_blur_sigma: 1.0
    mask_closing_px: 2
    resample: true
    min_segment_px: 3.0
    max_segment_px: 12.0
    point_spacing_px: 8.0
    auto_reinitialize: true
    motion_prediction: true
    velocity_smoothing: 0.5
    subpixel_outline: true
    near_contact_fit: true          # refit outlines that nearly touch across their gap
    outline_max_sagitta_px: 0.1
    reference_area_rate: 0.05
    settling_frames: 5
    # The histogram appearance (objects tracked with appearance: histogram)
    image_motion: true              # Lucas-Kanade similarity (or mean shift) before the fit
    appearance_update_rate: 0.05    # histograms follow the light at this rate a frame
    appearance_update_interval: 4   # ... updated every 4th frame, from confident pixels
    max_growth: 1.25                # area beyond 1.25 x the motion-scaled reference: pulled back
    max_deformation: 0.05           # a point moves at most 5 % of the object's size a frame
    histogram_max_iterations: 6     # greedy iterations a frame once settled
    max_snake_points: 64            # longer segments on large objects
    search_radius_factor: 2.0       # a lost object is searched for within 2 x its size
    loss:
      min_area_px: 30.0
      collapse_ratio: 0.25
      growth_warn_ratio: 2.5
      lost_colour_fraction: 0.35
      warn_colour_fraction: 0.7
      lost_border_fraction: 0.5
      warn_edge_fraction: 0.5
      warn_band_fraction: 0.25      # histogram objects: surroundings that look like the object
