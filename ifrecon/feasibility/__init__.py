"""Can the arm execute a trajectory? Tracking on the robot and the verdict with its evidence.

Needs the ``robots`` extra.
"""
