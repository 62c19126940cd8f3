# The demo's `slip` scenario: as grasp_extract with a heavy, slippery bolt (80 g, mu 0.4).
# The first, gentle grasp slips during extraction; a regrasp with more margin lifts it.
# Given to every node after its own defaults (see touch.yaml); the supervisor also gets
# grasp_supervisor's config/slip.yaml.
camera:
  ros__parameters:
    source: sim
    scenario: slip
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
