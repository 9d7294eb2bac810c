"""The compiled kinematics of a frame on a chain of one-DoF joints, against Pinocchio."""

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon.ik.chain import PRISMATIC, REVOLUTE, REVOLUTE_Z, SerialChain, evaluate  # noqa: E402

REFERENCES = ((True, pin.ReferenceFrame.LOCAL), (False, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED))


def _agree(model, fid, configurations):
    """Largest difference of placement and both Jacobians from Pinocchio's."""
    data = model.createData()
    chain = SerialChain.of(model, fid)
    assert chain is not None
    worst = 0.0
    for q in configurations:
        pin.framesForwardKinematics(model, data, q)
        placement = data.oMf[fid]
        for local, frame in REFERENCES:
            J_pin = pin.computeFrameJacobian(model, data, q, fid, frame)
            p, R, J = evaluate(chain, q, local, model.nv)
            worst = max(worst, np.abs(J - J_pin).max(),
                        np.abs(p - placement.translation).max(),
                        np.abs(R - placement.rotation).max())
    return worst


@pytest.mark.parametrize("name", ["xarm", "jaco"])
def test_the_shipped_arms_match_pinocchio_at_random_configurations(name, request):
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(0)
    configurations = [robot.q_of(rng.uniform(-3, 3, robot.nv)) for _ in range(200)]
    assert _agree(robot.model, robot.frame_id(), configurations) < 1e-12


def test_every_supported_joint_type_matches_pinocchio():
    model = pin.Model()
    parent = model.addJoint(0, pin.JointModelRevoluteUnaligned(np.array([0.0, 0.6, 0.8])),
                            pin.SE3.Random(), "unaligned")
    for k, joint in enumerate((pin.JointModelPY(), pin.JointModelRUBX(), pin.JointModelRX(),
                               pin.JointModelRY(),
                               pin.JointModelPrismaticUnaligned(np.array([0.6, 0.0, 0.8])),
                               pin.JointModelRZ())):
        parent = model.addJoint(parent, joint, pin.SE3.Random(), f"j{k}")
    fid = model.addFrame(pin.Frame("tip", parent, 0, pin.SE3.Random(), pin.FrameType.OP_FRAME))
    chain = SerialChain.of(model, fid)
    assert chain is not None
    assert chain.kind.tolist() == [REVOLUTE, REVOLUTE, PRISMATIC, 1, 1, 2, PRISMATIC,
                                   REVOLUTE_Z]
    rng = np.random.default_rng(1)
    configurations = []
    for _ in range(200):
        q = rng.uniform(-2, 2, model.nq)
        a = rng.uniform(-3, 3)
        q[2:4] = np.cos(a), np.sin(a)  # the continuous joint's (cos, sin) pair
        configurations.append(q)
    assert _agree(model, fid, configurations) < 1e-12


def test_a_frame_off_a_branch_sees_only_its_own_joints():
    model = pin.Model()
    a = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Random(), "a")
    model.addJoint(a, pin.JointModelRY(), pin.SE3.Random(), "b")  # the other branch
    c = model.addJoint(a, pin.JointModelRX(), pin.SE3.Random(), "c")
    fid = model.addFrame(pin.Frame("tip", c, 0, pin.SE3.Random(), pin.FrameType.OP_FRAME))
    chain = SerialChain.of(model, fid)
    assert chain.support.tolist() == [0, 1, 0, 1]
    q = np.array([0.3, -0.7, 1.1])
    _, _, J = evaluate(chain, q, False, model.nv)
    assert (J[:, 1] == 0).all()
    assert _agree(model, fid, [q]) < 1e-12


def test_a_model_with_a_joint_of_more_than_one_dof_has_no_chain():
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    fid = model.addFrame(pin.Frame("tip", j, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    assert SerialChain.of(model, fid) is None


def test_a_configuration_shorter_than_the_chain_reads_is_refused(jaco):
    chain = SerialChain.of(jaco.model, jaco.frame_id())
    with pytest.raises(ValueError, match="chain"):
        evaluate(chain, np.zeros(jaco.nq - 1), False, jaco.nv)
