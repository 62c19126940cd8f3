# The demo's `grasp_extract` scenario (section VI of the paper): finger1 and finger2 close on
# the bolt, squeeze a margin beyond touching and the arm lifts it. Given to every node after its
# own defaults (see touch.yaml); the supervisor also gets grasp_supervisor's
# config/grasp_extract.yaml.
camera:
  ros__parameters:
    source: sim
    scenario: grasp_extract
snake_tracker:
  ros__parameters:
    objects: [finger1, finger2, bolt]
    finger1:
      color_range: [170, 90, 60, 10, 255, 255]    # red
    finger2:
      color_range: [102, 90, 60, 122, 255, 255]   # blue
    bolt:
      color_range: [14, 90, 60, 34, 255, 255]     # yellow
contact_monitor:
  ros__parameters:
    objects: [finger1, finger2, bolt]
    pairs: []
