# snake_tracker parameters for bags/grasp_extract_realistic: no colour a user could name,
# so each part is given by its outline on the first frame (simplified to within 0.5 px, as a
# user would click it) and tracked with the histogram appearance (the default for an outline).
#   track_bag bags/grasp_extract_realistic --params bags/grasp_extract_realistic_tracker.yaml -o /tmp/result
# Everything not named here keeps the defaults of config/snake_tracker.yaml.
snake_tracker:
  ros__parameters:
    objects: [finger1, finger2, bolt]
    finger1:
      polygon: [227.5, 159.5, 227.6, 341.5, 229.6, 347.5, 234.2, 352.5, 240.7, 355.3, 246.3, 355.3, 251.2, 353.5, 255.1, 350.5, 258.3, 345.5, 259.5, 340.5, 259.5, 159.5]
    finger2:
      polygon: [379.5, 159.5, 379.6, 341.5, 381.6, 347.5, 386.2, 352.5, 392.7, 355.3, 398.3, 355.3, 403.2, 353.5, 407.1, 350.5, 410.3, 345.5, 411.5, 340.5, 411.5, 159.5]
    bolt:
      polygon: [297.5, 239.5, 291.5, 245.5, 291.5, 419.5, 347.5, 419.5, 347.5, 245.5, 341.5, 239.5]
    image_transport: compressed   # the bag holds /camera/image_raw/compressed
