"""Robot configuration files: parsing, validation and the messages of bad ones."""

import importlib.util
import math
from pathlib import Path

import pytest

from ifrecon.exceptions import BadRobotConfig
from ifrecon.robot.config import JointConfig, ToolConfig, parse_config, read_config

needs_pin = pytest.mark.skipif(importlib.util.find_spec("pinocchio") is None,
                               reason="the robots extra (pin) is not installed")

ROBOTS = Path(__file__).resolve().parents[2] / "robots"  # the shipped TOML files
HEAD = {"name": "arm", "urdf": "arm.urdf", "base_frame": "base", "flange_frame": "flange",
        "tool_frame": "tcp"}


def _config(*joints, **top):
    return HEAD | {"joints": list(joints)} | top


LIMITED = {"name": "j1", "lower_deg": -90.0, "upper_deg": 45.0, "velocity": 2.0,
           "home_deg": 30.0}
CONTINUOUS = {"name": "j2", "continuous": True, "velocity": 1.5, "home_deg": 200.0}

TOML = """name = "arm"
urdf = "arm.urdf"
base_frame = "base"
flange_frame = "flange"
tool_frame = "tcp"

[[joints]]
name = "j1"
lower_deg = -90.0
upper_deg = 45.0
velocity = 2.0

[[joints]]
name = "j2"
continuous = true
velocity = 1.5
home_deg = 200.0
"""


def test_a_toml_file_with_a_continuous_joint_parses_with_its_limits(tmp_path):
    f = tmp_path / "arm.toml"
    f.write_text(TOML)
    config = read_config(f)
    assert config.name == "arm" and config.path == str(f)
    j1, j2 = config.joints
    assert j1 == JointConfig("j1", math.radians(-90), math.radians(45), 2.0, 0.0, False)
    assert j2.continuous and j2.lower == -math.inf and j2.upper == math.inf
    assert j2.velocity == 1.5 and j2.home == pytest.approx(math.radians(200))


def test_optional_keys_take_their_defaults():
    config = parse_config(_config(LIMITED), "arm.toml")
    assert config.tool is None and config.description == "" and config.limits_source == ""
    assert config.tool_radius == 0.04


def test_the_tool_frame_table_is_read_with_zero_defaults():
    config = parse_config(_config(LIMITED, tool={"name": "tcp", "parent": "flange",
                                                 "xyz": [0, 0, 0.172]}), "arm.toml")
    assert config.tool == ToolConfig("tcp", "flange", (0.0, 0.0, 0.172), (0.0, 0.0, 0.0))


def test_the_shipped_jaco2_has_four_continuous_joints():
    config = read_config(ROBOTS / "jaco2.toml")
    assert [j.continuous for j in config.joints] == [True, False, True, False, True, False,
                                                     True]
    assert math.degrees(config.joints[1].lower) == pytest.approx(47.0)


def test_unknown_top_level_keys_are_refused_and_the_known_ones_listed():
    with pytest.raises(BadRobotConfig, match=r"unknown keys \['colour'\].*tool_radius"):
        parse_config(_config(LIMITED, colour="red"), "arm.toml")


def test_unknown_joint_keys_are_refused_naming_the_joint():
    with pytest.raises(BadRobotConfig, match=r"joint 'j1': unknown keys \['effort'\]"):
        parse_config(_config(LIMITED | {"effort": 10}), "arm.toml")


@pytest.mark.parametrize(("joint", "message"), [
    (CONTINUOUS | {"lower_deg": 0.0}, "a continuous joint has no lower/upper limits"),
    (LIMITED | {"velocity": 0.0}, "velocity must be > 0"),
    (LIMITED | {"home_deg": 90.0}, "home_deg outside its limits"),
    (LIMITED | {"velocity": True}, "found True; expected a finite number"),
    (LIMITED | {"upper_deg": math.inf}, "expected a finite number"),
    ({"velocity": 1.0}, r"joints\[0\]: expected a table with a name"),
])
def test_a_bad_joint_is_refused_with_the_reason(joint, message):
    with pytest.raises(BadRobotConfig, match=message):
        parse_config(_config(joint), "arm.toml")


def test_a_configuration_needs_at_least_one_joint():
    with pytest.raises(BadRobotConfig, match="one or more"):
        parse_config(_config(), "arm.toml")


def test_a_negative_tool_radius_is_refused():
    with pytest.raises(BadRobotConfig, match="tool_radius"):
        parse_config(_config(LIMITED, tool_radius=-0.01), "arm.toml")


def test_a_tool_offset_that_is_not_three_numbers_is_refused():
    with pytest.raises(BadRobotConfig, match="tool.xyz"):
        parse_config(_config(LIMITED, tool={"name": "t", "parent": "flange", "xyz": [0, 1]}),
                     "arm.toml")


def test_a_file_that_is_not_toml_is_refused_naming_it(tmp_path):
    f = tmp_path / "arm.toml"
    f.write_text("name = \n")
    with pytest.raises(BadRobotConfig, match="cannot read TOML") as err:
        read_config(f)
    assert str(f) in str(err.value)


@needs_pin
@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('name = "x"', "missing keys"),
        ('name="x"\nurdf="a.urdf"\nbase_frame="b"\nflange_frame="f"\ntool_frame="t"\n'
         '[[joints]]\nname="j"\nvelocity=1\n', "lower_deg and upper_deg"),
        ('name="x"\nurdf="a.urdf"\nbase_frame="b"\nflange_frame="f"\ntool_frame="t"\n'
         '[[joints]]\nname="j"\nlower_deg=10\nupper_deg=0\nvelocity=1\n', "below upper"),
        ('name="x"\nurdf="missing.urdf"\nbase_frame="b"\nflange_frame="f"\ntool_frame="t"\n'
         '[[joints]]\nname="j"\ncontinuous=true\nvelocity=1\n', "not found"),
        ('name="x"\nurdf="a.urdf"\nbase_frame="b"\nflange_frame="f"\ntool_frame="t"\n'
         'colour=1\n[[joints]]\nname="j"\ncontinuous=true\nvelocity=1\n', "unknown keys"),
    ],
)
def test_bad_robot_configs_are_explained(tmp_path, text, message):
    from ifrecon.robot.model import load_robot

    f = tmp_path / "r.toml"
    f.write_text(text)
    with pytest.raises(BadRobotConfig, match=message) as err:
        load_robot(str(f))
    assert str(f) in str(err.value)
