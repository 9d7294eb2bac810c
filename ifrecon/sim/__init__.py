"""Interface-limited teleoperation simulator for the paper's six ADL tasks.

Needs the ``robots`` extra: the simulated arm executes every command through the IK stage.
"""
