"""The shipped example demonstrations are what tools/make_examples.py makes."""

import importlib.util
from pathlib import Path

from ifrecon import load
from ifrecon.examples import example_paths

ROOT = Path(__file__).resolve().parent.parent


def test_shipped_examples_are_reproducible():
    spec = importlib.util.spec_from_file_location("make_examples", ROOT / "tools" /
                                                  "make_examples.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    made = module.examples()
    for path in example_paths():
        assert load(path).equals(made[path.name]), path.name
