"""Self-collision and the table plane, on the shipped xArm7 and Gen2 Jaco 7-DoF."""

import math
import xml.etree.ElementTree as ET
from itertools import pairwise

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.exceptions import BadInput, BadParameter, BadRobotConfig
from ifrecon.robot.model import config_dir
from ifrecon.robot.self_collision import TABLE, TOOL, SelfCollisionModel

ARMS = ("xarm7", "jaco2")
J2 = "j2s7s300_link_"

# The elbow bent to 20° and the wrist folded back to 160°: the gripper lies against link2,
# the upper arm, and nothing else touches.
XARM_FOLDED = np.radians([0.0, 10.0, 0.0, 20.0, 0.0, 160.0, 0.0])
# Joint 4 at its 30° limit (the elbow folded shut): the hand lies against link_2.
JACO_FOLDED = np.radians([257.0, 208.0, 209.0, 30.0, -26.0, 277.0, -111.0])
# Shoulder and elbow lowered from home: the tool centre point 26 mm below the base's plane.
XARM_LOW = np.radians([0.0, 20.0, 0.0, 40.0, 0.0, 60.0, 0.0])
# Tool pointing down, 5 mm below the base's plane: tilted ±50° at joint 6 it clears it.
XARM_DIP = np.radians([0.0, 15.0, 0.0, 40.0, 0.0, 60.0, 0.0])


@pytest.fixture(scope="module")
def robots(xarm, jaco):
    return {"xarm7": xarm, "jaco2": jaco}


@pytest.fixture(scope="module")
def models(robots):
    return {name: SelfCollisionModel(robot) for name, robot in robots.items()}


@pytest.fixture(scope="module")
def no_table(robots):
    return {name: SelfCollisionModel(robot, table=None) for name, robot in robots.items()}


def _disabled(name):
    root = ET.parse(config_dir() / f"{name}.srdf").getroot()
    return {frozenset((d.get("link1"), d.get("link2"))) for d in root.iter("disable_collisions")}


def _line(a, b, n):
    return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)


@pytest.mark.parametrize("name", ARMS)
def test_the_srdf_next_to_the_robot_toml_is_used(models, name):
    assert models[name].srdf == config_dir() / f"{name}.srdf"


@pytest.mark.parametrize(("name", "self_pairs"), [("xarm7", 17), ("jaco2", 24)])
def test_every_pair_but_the_disabled_ones_is_checked_and_the_table_with_moving_links(
        models, name, self_pairs):
    pairs = models[name].pairs
    own = [p for p in pairs if TABLE not in p]
    assert len(own) == self_pairs
    assert not {frozenset(p) for p in own} & _disabled(name)
    # the table meets every body that can change height: link 2 onwards and the tool
    assert sorted(b for a, b in pairs if a == TABLE) == sorted(
        {b for p in own for b in p} - {"link_base", "link1", f"{J2}base", f"{J2}1"})


@pytest.mark.parametrize("name", ARMS)
def test_the_home_configuration_is_free(robots, models, name):
    gap, body1, body2 = models[name].at(robots[name].home)
    assert gap > 0.05, (body1, body2)
    assert models[name].along(robots[name].home[None]).free


@pytest.mark.parametrize("name", ARMS)
def test_adjacent_links_touch_at_home_but_are_not_reported(robots, models, name, tmp_path):
    nothing = tmp_path / "none.srdf"
    nothing.write_text('<robot name="none"/>')
    everything = SelfCollisionModel(robots[name], table=None, srdf=nothing)
    gaps = everything.gaps(robots[name].home)
    touching = {frozenset(p) for p, g in zip(everything.pairs, gaps) if g <= 0}
    links = ["link_base", *[f"link{k}" for k in range(1, 8)]] if name == "xarm7" else \
        [f"{J2}base", *[f"{J2}{k}" for k in range(1, 8)]]
    adjacent = {frozenset(p) for p in pairwise(links)}
    assert adjacent <= touching  # their hulls meet at the joints
    assert not adjacent & {frozenset(p) for p in models[name].pairs}


@pytest.mark.parametrize(("name", "folded", "upper_arm"),
                         [("xarm7", XARM_FOLDED, "link2"), ("jaco2", JACO_FOLDED, f"{J2}2")])
def test_the_gripper_folded_into_the_upper_arm_is_a_contact_naming_both(
        no_table, name, folded, upper_arm):
    model = no_table[name]
    gap, body1, body2 = model.at(folded)
    assert gap < 0 and {body1, body2} == {upper_arm, TOOL}


@pytest.mark.parametrize(("name", "folded", "upper_arm"),
                         [("xarm7", XARM_FOLDED, "link2"), ("jaco2", JACO_FOLDED, f"{J2}2")])
def test_folding_the_elbow_shut_meets_the_upper_arm_first(models, name, folded, upper_arm):
    start = folded.copy()
    start[3] = math.radians(90.0)  # the elbow half open
    model = models[name]
    assert model.at(start).gap > 0
    result = model.along(_line(start, folded, 500))
    assert result.contact is not None
    assert {result.contact.body1, result.contact.body2} == {upper_arm, TOOL}
    assert result.contact.gap <= model.resolution
    assert upper_arm in str(result.contact) and TOOL in str(result.contact)


def test_the_tool_below_the_table_touches_it(xarm, models, no_table):
    gap, body1, body2 = models["xarm7"].at(XARM_LOW)
    assert gap < -0.02 and (body1, body2) == (TABLE, TOOL)
    assert no_table["xarm7"].at(XARM_LOW).gap > 0.02  # nothing else touches


def test_the_jaco_hand_below_the_table_touches_it(jaco, models, no_table):
    low = jaco.home.copy()
    low[1] += math.radians(30.0)  # the tool centre point at the base's plane
    gaps = dict(zip(models["jaco2"].pairs, models["jaco2"].gaps(low)))
    assert gaps[TABLE, TOOL] < 0
    assert all(g > 0 for pair, g in gaps.items() if TABLE not in pair)
    assert no_table["jaco2"].at(low).gap > 0.02


def test_the_table_height_is_taken_in_the_base_frame(xarm):
    lower = SelfCollisionModel(xarm, table=-0.1)  # a table 10 cm below the base
    gap, body1, body2 = lower.at(XARM_LOW)
    assert (body1, body2) == (TABLE, TOOL) and gap == pytest.approx(0.1 - 0.0414, abs=2e-3)


def test_a_contact_between_two_free_rows_is_caught(xarm, models):
    model = models["xarm7"]
    first, second = XARM_DIP.copy(), XARM_DIP.copy()
    first[5] -= math.radians(50.0)
    second[5] += math.radians(50.0)
    assert model.at(first).gap > 0 and model.at(second).gap > 0
    assert model.at(XARM_DIP).gap < 0  # half-way, the tool points down into the table
    result = model.along(np.array([first, second]))
    contact = result.contact
    assert contact is not None and (contact.row, contact.body1, contact.body2) == \
        (0, TABLE, TOOL)
    assert 0 < contact.fraction < 1
    assert np.all(result.clearance > 0)  # both rows are free; the motion between is not
    touching = first + contact.fraction * (second - first)
    assert model.at(touching).gap <= model.resolution


@pytest.mark.parametrize("name", ARMS)
def test_clearance_bounds_every_rows_gap_and_all_before_the_first_contact_is_free(
        robots, models, name):
    robot, model = robots[name], models[name]
    rng = np.random.default_rng(7)
    lower = np.where(np.isfinite(robot.lower), robot.lower, -math.pi)
    upper = np.where(np.isfinite(robot.upper), robot.upper, math.pi)
    ends = np.vstack([robot.home, rng.uniform(lower, upper, (3, robot.nv))])
    path = np.concatenate([_line(a, b, 150)[:-1] for a, b in pairwise(ends)])
    result = model.along(path)
    exact = np.array([model.gaps(q).min() for q in path])
    assert np.all(result.clearance <= exact + 1e-5)
    assert result.evaluations < len(path)
    contact = result.contact
    assert contact is not None  # these random ends reach into the table
    before = [path[k] + f * (path[k + 1] - path[k]) for k in range(contact.row + 1)
              for f in np.arange(8) / 8 if k + f < contact.row + contact.fraction]
    assert all(model.at(q).gap > 0 for q in before)


@pytest.mark.parametrize("name", ARMS)
def test_an_hour_of_rows_is_proven_free_from_few_configurations(robots, models, name):
    robot = robots[name]
    t = np.arange(360_000) * 0.01  # an hour at 100 Hz
    periods = np.array([17.0, 23.0, 29.0, 31.0, 37.0, 41.0, 43.0])  # [s]
    path = robot.home + 0.15 * np.sin(2 * np.pi * t[:, None] / periods)
    result = models[name].along(path)
    assert result.free and np.all(result.clearance > 0)
    assert result.evaluations < 10_000


def test_a_contact_blocks_into_a_long_path_is_found_and_every_row_before_it_bounded(
        xarm, models):
    # the path's turning is summed a block of 8,192 rows at a time: a contact in the third
    # block, after rows that wander, is found where a row-by-row search finds it
    t = np.arange(18_000) * 0.01
    wander = xarm.home + 0.1 * np.sin(2 * np.pi * t[:, None] / np.arange(3.0, 10.0))
    path = np.concatenate([wander, _line(wander[-1], XARM_LOW, 400)])
    model = models["xarm7"]
    result = model.along(path)
    exact_first = next(k for k in range(len(wander), len(path))
                       if model.gaps(path[k]).min() <= model.resolution)
    contact = result.contact
    assert contact is not None and len(wander) <= contact.row <= exact_first
    rows = np.r_[np.arange(0, len(path), 97), 8191, 8192, 16383, 16384, exact_first]
    exact = np.array([model.gaps(path[k]).min() for k in rows])
    assert np.all(result.clearance[rows] <= exact + 1e-5)


def test_a_row_in_contact_is_the_contact_row(models):
    path = np.array([XARM_LOW, XARM_LOW])
    contact = models["xarm7"].along(path).contact
    assert contact is not None and (contact.row, contact.fraction) == (0, 0.0)


def test_an_srdf_naming_an_unknown_link_is_refused_listing_the_bodies(xarm, tmp_path):
    srdf = tmp_path / "bad.srdf"
    srdf.write_text('<robot name="x"><disable_collisions link1="link3" link2="lnk4" '
                    'reason="Adjacent"/></robot>')
    with pytest.raises(BadRobotConfig, match=r"'lnk4'.*Bodies: .*link4.*tool"):
        SelfCollisionModel(xarm, srdf=srdf)


@pytest.mark.parametrize(("key", "value"), [("padding", -0.001), ("padding", math.nan),
                                            ("table", math.inf), ("resolution", 0.0),
                                            ("table", "low")])
def test_a_bad_length_is_refused(xarm, key, value):
    with pytest.raises(BadParameter, match=key):
        SelfCollisionModel(xarm, **{key: value})


def test_joints_of_the_wrong_shape_are_refused(models):
    model = models["xarm7"]
    with pytest.raises(BadInput, match="SelfCollisionModel.at"):
        model.at(np.zeros(6))
    with pytest.raises(BadInput, match=r"shape \(N, 7\)"):
        model.along(np.zeros(7))


@pytest.mark.parametrize("text", [None, '<robot name="x"><disable_collisions'])
def test_an_srdf_that_cannot_be_read_is_refused(xarm, tmp_path, text):
    srdf = tmp_path / "arm.srdf"
    if text is not None:
        srdf.write_text(text)
    with pytest.raises(BadRobotConfig, match="cannot read SRDF"):
        SelfCollisionModel(xarm, srdf=srdf)
