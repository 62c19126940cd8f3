"""Active contours (snakes) that track gripper fingers and objects in camera images, and the
contact distances between them.
"""
