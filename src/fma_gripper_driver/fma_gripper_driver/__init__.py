"""Driver for the valve board of an FMA (flexible micro actuator) pneumatic gripper, and a board
emulator.
"""
