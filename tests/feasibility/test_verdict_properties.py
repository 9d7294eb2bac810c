"""Properties of the verdict on random lifted demos of both arms (issue 15's acceptance).

Every ``feasible`` report's joints are checked independently of the check that produced them
(Pinocchio's forward kinematics at every row, position limits, speeds and accelerations), and
no ``out of reach`` verdict stands for a pose this test's own multi-start IK reaches (other
seeds than the check's, and more of them).
"""

import pytest
from hypothesis import HealthCheck, given, settings

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon import reconstruct
from ifrecon.feasibility.check import check_feasibility
from ifrecon.feasibility.motion import motion
from ifrecon.feasibility.path_search import verify_path
from ifrecon.feasibility.reach import reach
from ifrecon.robot.model import load_robot
from tests.lift.scripts import from_home, one_axis_scripts


def scripts():
    """Moves some far enough to leave the arm's reach."""
    return one_axis_scripts(0.6, 1.5, 0.1)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["xarm7", "jaco2"])
def test_property_feasible_joints_keep_every_limit_and_out_of_reach_is_never_reachable(name):
    robot = load_robot(name)
    seen = []

    @settings(max_examples=8, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(scripts())
    def run(script):
        moves, offset = script
        demo = reconstruct(from_home(robot, moves, offset, speed=0.06,
                                     angular_speed=0.3)).demo
        report = check_feasibility(demo, robot)
        seen.append(report.verdict)
        if report.feasible:
            bad = verify_path(robot, report.joints, demo.position, demo.orientation,
                              demo.time, acceleration=robot.acceleration)
            assert bad is None, bad
            moved = motion(report.joints, demo.time, robot.acceleration, robot.velocity)
            assert moved.acceleration_ratio.max() <= 1 + 1e-6
            assert (moved.peak_velocity <= robot.velocity * (1 + 1e-6)).all()
            assert (robot.margins(report.joints) >= 0).all()
        if report.verdict == "out of reach":
            row = report.first_failure
            ours = reach(robot, demo.position[row], demo.orientation[row], seeds=80, seed=7)
            assert not ours.reachable, report.reason

    run()
    # the draws exercise both sides: feasible demos and demos that leave the arm's reach
    assert "feasible" in seen and len(set(seen)) > 1, seen
