"""The data model every stage shares: demonstrations, pose trajectories, interfaces, parameters.

Below every other folder: nothing here imports from a stage.
"""
