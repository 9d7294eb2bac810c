"""A whole trajectory in one compiled loop: the same steps as DifferentialIK.step."""

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon import reconstruct  # noqa: E402
from ifrecon.ik.differential_ik import DifferentialIK  # noqa: E402
from ifrecon.ik.path_tracking import measure_path, track_path  # noqa: E402
from ifrecon.sim.synthetic import PICK_AND_PLACE, staircase  # noqa: E402


def _demo(robot):
    p, q = robot.fk(robot.home)
    return reconstruct(staircase(PICK_AND_PLACE, "sip-puff", start_position=p,
                                 start_orientation=q, speed=0.05)).demo


def _stepped(robot, demo):
    """The reference: one DifferentialIK.step a sample, from Python, through Pinocchio."""
    ik = DifferentialIK(robot, solver="active-set")
    base = robot.to_world(pin.SE3.Identity())
    joints, errors, speeds = [robot.home.copy()], [0.0], [np.zeros(robot.nv)]
    for k in range(1, len(demo)):
        dt = demo.time[k] - demo.time[k - 1]
        dq = ik.step(base * pin.XYZQUATToSE3(np.r_[demo.position[k], demo.orientation[k]]), dt)
        joints.append(ik.angles.copy())
        errors.append(ik.state.position_error)
        speeds.append(np.abs(dq) / (robot.velocity * dt))
    return np.array(joints), np.array(errors), np.array(speeds)


def _track(robot, demo, stop=None):
    ik = DifferentialIK(robot, solver="active-set")
    base = robot.to_world(pin.SE3.Identity())
    record = track_path(ik, ik.chain, robot.home, demo.position, demo.orientation, demo.time,
                        base.rotation, base.translation, stop)
    return ik, record


@pytest.mark.parametrize("name", ["xarm", "jaco"])
def test_the_compiled_loop_takes_the_steps_of_the_stepped_stage(name, request):
    robot = request.getfixturevalue(name)
    demo = _demo(robot)
    joints, errors, speeds = _stepped(robot, demo)
    ik, record = _track(robot, demo)
    assert len(record.joints) == len(demo)
    np.testing.assert_allclose(record.joints, joints, atol=1e-10)
    np.testing.assert_allclose(record.position_error[1:], errors[1:], atol=1e-12)
    np.testing.assert_allclose(record.speeds(), speeds, atol=1e-9)
    np.testing.assert_array_equal(record.speeds(5, 9), record.speeds()[5:9])
    assert record.failed_steps == []
    # and it tracks: within 10 µm, but where the lift joins segments with a step in speed,
    # which the joints take up within their acceleration limits (4 rad/s² on the Jaco2)
    assert np.median(record.position_error) < 1e-5 and record.position_error.max() < 1e-3
    # the stage is left at the last sample, Pinocchio's data with it
    np.testing.assert_allclose(ik.angles, record.joints[-1], atol=0)
    p, _ = robot.fk(ik.angles)
    np.testing.assert_allclose(robot.to_world(pin.SE3.Identity()).actInv(ik.pose).translation,
                               p, atol=1e-12)


def test_tracking_stops_after_the_first_sample_beyond_the_tolerance(xarm):
    demo = _demo(xarm)
    far = demo.position.copy()
    far[200:] += [0.0, 0.0, 5.0]  # out of reach from row 200 on
    demo = demo.with_(position=far)
    _, record = _track(xarm, demo, stop=(1e-3, np.radians(1.0), -np.inf))
    assert len(record.joints) == 201
    assert record.position_error[200] > 1e-3 and record.position_error[:200].max() < 1e-3
    assert not record.complete
    # the record holds the rows tracked, in arrays of their own: the rest is freed
    for a in (record.joints, record.position_error):
        assert a.base is None and not a.flags.writeable


def test_recorded_joints_are_measured_as_pinocchio_measures_them(jaco):
    demo = _demo(jaco)
    _, record = _track(jaco, demo)
    ik = DifferentialIK(jaco, solver="active-set")
    base = jaco.to_world(pin.SE3.Identity())
    pos_err, rot_err, ratio, manip = measure_path(ik, ik.chain, record.joints, demo.position,
                                                  demo.orientation, base.rotation,
                                                  base.translation)
    data = jaco.model.createData()
    fid = jaco.frame_id()
    for k in range(0, len(demo), 97):
        q = jaco.q_of(record.joints[k])
        J = pin.computeFrameJacobian(jaco.model, data, q, fid,
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        pin.framesForwardKinematics(jaco.model, data, q)
        target = base * pin.XYZQUATToSE3(np.r_[demo.position[k], demo.orientation[k]])
        pose = data.oMf[fid]
        assert pos_err[k] == pytest.approx(np.linalg.norm(target.translation - pose.translation),
                                           abs=1e-13)
        assert rot_err[k] == pytest.approx(
            np.linalg.norm(pin.log3(target.rotation @ pose.rotation.T)), abs=1e-9)
        s = np.linalg.svd(np.r_[J[:3] / 0.3, J[3:]], compute_uv=False)
        assert ratio[k] == pytest.approx(s[-1] / s[0], rel=1e-7)
        assert manip[k] == pytest.approx(np.prod(s), rel=1e-6)
    np.testing.assert_allclose(pos_err, record.position_error, atol=1e-13)
