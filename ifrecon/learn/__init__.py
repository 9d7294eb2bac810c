"""Before policy training: lifted datasets, exports, behaviour cloning and rollouts.

Needs the ``learn`` extra (torch, pyarrow, h5py) for training and export.
"""
