"""One registry of input formats (io/formats.py): recordings given without their map are
named as what they are, with the option they need; the help lists every format."""

from pathlib import Path

import pytest

from ifrecon.cli import main
from ifrecon.cli.convert import INPUT_HELP, INPUTS_HELP
from ifrecon.io.formats import READERS, reader_of

REFERENCE = Path(__file__).parent / "data" / "lerobot-v3-reference"


def test_the_help_names_every_format_and_its_option():
    for reader in READERS.values():
        if reader.option:
            assert reader.option in INPUT_HELP and reader.option in INPUTS_HELP
    for suffix in (".csv", ".npz", ".bag", ".db3", ".mcap"):
        assert suffix in INPUT_HELP


@pytest.mark.parametrize("command", [["check", "--robot", "xarm7"], ["reconstruct", "-o", "x"],
                                     ["view", "--robot", "xarm7"]])
def test_a_recording_without_its_map_is_named_with_the_option_it_needs(tmp_path, capsys,
                                                                      command):
    pytest.importorskip("rosbags")
    from tests.io.test_bag_format import write_demo_bag

    bag = write_demo_bag(tmp_path / "demo.bag", "ros1")
    name, *rest = command
    rest = [a if a != "x" else str(tmp_path / "out.csv") for a in rest]
    for path, option in ((bag, "--topics"), (REFERENCE, "--features")):
        assert main([name, str(path), *rest]) == 2
        err = capsys.readouterr().err
        assert f"give {option} MAP.toml" in err and "Traceback" not in err, err
    assert reader_of(bag).name == "ros-bag" and reader_of(REFERENCE).name == "lerobot"
    assert reader_of(tmp_path / "x.csv").name == "csv"
