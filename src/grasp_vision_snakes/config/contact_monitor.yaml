# Defaults of the contact_monitor node: the simulator's touch scenario.
contact_monitor:
  ros__parameters:
    objects: [finger1, block]
    pairs: []        # "a|b" strings; empty: every pair of objects
