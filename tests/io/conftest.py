"""The export tests use the learn tests' simulated demos and their dataset, and one
simulated pick-and-place folder (tests/io/simulated.py)."""

from tests.io.simulated import simulated_folder
from tests.learn.conftest import dataset, demo_folder, demos

__all__ = ["dataset", "demo_folder", "demos", "simulated_folder"]
