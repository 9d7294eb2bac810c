"""Differential inverse kinematics as a box-constrained QP, one step per sample.

``differential_ik.py`` (the step), ``solvers/`` (one QP backend a file and their registry),
``kernels.py`` (the step's compiled arithmetic), ``workspace.py`` (its buffers),
``singularity.py`` (JParse). Needs the ``robots`` extra.
"""
