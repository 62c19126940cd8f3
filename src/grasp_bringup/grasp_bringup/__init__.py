"""Bring-up of the visual grasping graph: demo, bag play and record, run reports, the shared Fast
DDS profile.
"""
