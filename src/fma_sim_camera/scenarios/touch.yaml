# The touch experiment of the paper (section V): one finger bends until it touches a block.
#
# Lengths in metres in the image plane (X right, Y up, origin at the image centre), angles
# in degrees, colours [r, g, b]. Every tracked part (fingers, objects) has its own saturated
# hue; palm, arm, table and background are neutral. Chamber a of finger1 faces away from the
# block: inflating finger1_a bends the finger towards it (about 110 kPa to touch).
name: touch
description: finger1 bends right (inflate finger1_a) until it touches the fixed green block.

camera:
  width: 640
  height: 480
  pixels_per_metre: 4000.0   # 0.25 mm a pixel
  distance: 0.16             # m: gives the pinhole focal length 640 px

render:
  background_top: [34, 36, 42]
  background_bottom: [52, 54, 60]
  noise_std: 2.0             # sensor noise, 8-bit levels
  blur_sigma: 0.0            # px, optional defocus
  shading: 0.2               # shapes darken by up to 20 % towards their bottom right
  lighting_drift: 0.0        # relative amplitude of a slow brightness change
  drift_period: 10.0         # s

table:
  top: -0.045
  color: [84, 84, 88]

arm:
  x: -0.02
  palm_bottom: 0.02          # m above the image centre at z = 0
  palm_size: [0.04, 0.01]
  arm_width: 0.016
  color: [128, 128, 128]
  max_speed: 0.02            # m/s
  z_range: [-0.005, 0.03]    # m, commands are clamped to it

finger_defaults:
  length: 0.045              # m, rest length L0
  radius: 0.004              # m: 32 px wide
  chamber_offset: 0.002      # m, r: chamber centres from the axis
  stiffness: 150.0           # N/m at the contact point
  strain:
    gain_per_pa: 6.0e-7      # strain per Pa (or curve: {pressure_pa: [...], strain: [...]})
    max_strain: 0.1          # the rubber saturates (bending at most 86°)

fingers:
  finger1:
    base_x: -0.02
    mount_angle_deg: 180     # chamber a faces image left, so it bends the finger right
    color: [220, 50, 50]

objects:
  block:
    kind: fixed
    center: [0.014, -0.018]
    size: [0.018, 0.02]      # 72 x 80 px
    color: [60, 190, 80]
    material: wood           # the realistic look: what it is made of

# look: realistic          # or flat (the default); the camera's `look` parameter overrides it
# realistic: {...}         # light, shadows, sensor, distractors: see the package README

randomization:               # used for seeds other than 0
  position: 0.002            # m, ± shift of the gripper and of each object
  size: 0.1                  # ± relative size of each object
  hue_deg: 6.0               # ± hue of each colour
  noise_std: [1.0, 4.0]
