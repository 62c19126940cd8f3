"""Supervisor that drives a soft pneumatic gripper through touch, grasp and extraction, checking
each step by vision.
"""
