"""The realistic look: materials, procedural textures, a key light with shadows, a sensor.

Pure numpy and OpenCV, no ROS. :class:`renderer.RealisticRenderer` draws the same world as
:class:`fma_sim_camera.render.Renderer` (the flat look), with the same exact ground truth.
"""
