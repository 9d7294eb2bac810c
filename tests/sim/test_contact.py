"""ifrecon/sim/contact.py: the arm's links, its tool and what it carries against a task's scene."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.core.demonstration import Demonstration
from ifrecon.core.interface import JOYSTICK
from ifrecon.learn.rollout import outcome
from ifrecon.robot.model import load_robot, pin
from ifrecon.sim.contact import LIFT_OFF, TaskContact
from ifrecon.sim.geometry import TaskFrame, point_clearance
from ifrecon.sim.simulate import waypoint_targets
from ifrecon.sim.tasks import TASKS

ARM = load_robot("xarm7")
THROUGH_THE_SHELF = np.array([0.24, 1.22, 0.02, 1.93, 1.37, 2.05, -0.87])
"""A configuration whose wrist (link6) is inside the pour task's shelf while the tool point is
9 cm clear of every obstacle (found by sampling near home on the xArm7) [rad]."""


def _moved(joints, task):
    """A demonstration of the arm through ``joints`` (N, 7) [rad], poses by forward kinematics."""
    poses = np.array([np.r_[ARM.fk(q)] for q in joints])
    n = len(joints)
    return Demonstration(time=np.arange(n) * 0.01, position=poses[:, :3],
                         orientation=poses[:, 3:], gripper=np.zeros(n),
                         mode=np.ones(n, dtype=int), interface=JOYSTICK, joints=joints,
                         robot=ARM.name, task=task)


def test_an_arm_link_through_the_shelf_fails_collision_free_though_the_tool_point_is_clear():
    t = TASKS["pour"]
    path = ARM.home + np.linspace(0.0, 1.0, 60)[:, None] * (THROUGH_THE_SHELF - ARM.home)
    demo = _moved(path, "pour")
    tf = TaskFrame(ARM)
    fixed = [tf.obstacle(o.obstacle) for o in t.objects if not o.movable]
    # the tool point, all that the evaluation looked at before, stays clear of everything
    assert point_clearance(fixed, demo.position).min() > 0.05
    checks, why = outcome(t, ARM, demo)
    assert not checks["Collision free?"] and not checks["Overall success?"]
    assert why["Collision free?"].startswith("collision: link6 inside 'shelf' at row ")
    assert checks["Within joint limits?"]
    # and it is the link: the path that stops short of the shelf is free
    checks, _ = outcome(t, ARM, _moved(path[:20], "pour"))
    assert checks["Collision free?"]


def _holding(contact, tool, height):
    """The gap with the tool ``height`` [m] above the grasp pose, the arm at home."""
    raised = tool.translation + np.array([0.0, 0.0, height])
    return contact.at(ARM.home, pin.SE3(tool.rotation, raised))


def test_a_grasped_cup_may_touch_the_table_it_stood_on_only_until_it_lifts_off():
    # the links at home are far from everything: the gaps measured are the carried cup's
    t = TASKS["pick-and-place"]
    grasp = waypoint_targets(t, TaskFrame(ARM))[[w.name for w in t.waypoints].index("grasp")]
    tool = pin.SE3(grasp.rotation, grasp.position)
    contact = TaskContact(t, ARM)
    contact.reset(t.gripper)
    contact.follow(tool, 1.0)  # picks the cup up where it stands on the table
    assert contact.lifting
    standing = _holding(contact, tool, 0.0)
    assert standing.part != "cup (carried)" and standing.distance > 0.1  # the cup exempt
    lifted = _holding(contact, tool, 2 * LIFT_OFF)
    assert not contact.lifting
    assert lifted.part == "cup (carried)" and lifted.obstacle == "table"
    assert lifted.distance == pytest.approx(2 * LIFT_OFF, abs=1e-6)
    # lifted off, the table is kept clear of again: set back down into it, the cup collides
    pressed = _holding(contact, tool, -0.002)
    assert pressed.part == "cup (carried)" and pressed.obstacle == "table"
    assert pressed.distance == pytest.approx(-0.002, abs=1e-6)
