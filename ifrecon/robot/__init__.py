"""Robot models: configuration files, the Pinocchio model, and scenes of obstacles.

Needs the ``robots`` extra (Pinocchio, example-robot-data).
"""
