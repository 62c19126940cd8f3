# A failure case of the paper made real: a heavy, slippery bolt. The gentle grasp that lifts
# the grasp_extract bolt lets this one slip during extraction; it needs a much firmer one.
#
# Units as in touch.yaml. Inflating finger1_a and finger2_a closes the grasp.
name: slip
description: a heavy, slippery bolt; a grasp that lifts the grasp_extract bolt lets this one slip.

camera:
  width: 640
  height: 480
  pixels_per_metre: 4000.0
  distance: 0.16

render:
  background_top: [34, 36, 42]
  background_bottom: [52, 54, 60]
  noise_std: 2.0
  blur_sigma: 0.0
  shading: 0.2
  lighting_drift: 0.0
  drift_period: 10.0

table:
  top: -0.045
  color: [84, 84, 88]

arm:
  x: 0.0
  palm_bottom: 0.02
  palm_size: [0.06, 0.01]
  arm_width: 0.016
  color: [128, 128, 128]
  max_speed: 0.02
  z_range: [-0.005, 0.03]

finger_defaults:
  length: 0.045
  radius: 0.004
  chamber_offset: 0.002
  stiffness: 150.0
  strain:
    gain_per_pa: 6.0e-7
    max_strain: 0.1

fingers:
  finger1:
    base_x: -0.019
    mount_angle_deg: 180     # bends right, towards the bolt
    color: [220, 50, 50]
  finger2:
    base_x: 0.019
    mount_angle_deg: 0       # bends left, towards the bolt
    color: [50, 100, 230]

objects:
  bolt:
    kind: free               # slides vertically: gravity against the fingers' friction
    center: [0.0, -0.0225]   # standing on the table
    size: [0.014, 0.045]     # 56 x 180 px
    chamfer: 0.0015
    mass: 0.08               # kg: four times the grasp_extract bolt
    friction: 0.4            # slippery: it needs about 2.5 times the contact pressure
    color: [230, 190, 40]
    material: steel           # the realistic look: what it is made of
    shape: cylinder          # the realistic look: a round bolt

# look: realistic          # or flat (the default); the camera's `look` parameter overrides it
# realistic: {...}         # light, shadows, sensor, distractors: see the package README

randomization:
  position: 0.002
  size: 0.1
  hue_deg: 6.0
  noise_std: [1.0, 4.0]
