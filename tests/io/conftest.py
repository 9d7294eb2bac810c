"""The export tests use the learn tests' simulated demos and their dataset."""

from tests.learn.conftest import dataset, demo_folder, demos

__all__ = ["dataset", "demo_folder", "demos"]
