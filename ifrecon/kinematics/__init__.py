"""Robot models, differential inverse kinematics as a QP, and feasibility checks.

Needs the ``robots`` extra (Pinocchio, example-robot-data, OSQP, qpsolvers).
"""
