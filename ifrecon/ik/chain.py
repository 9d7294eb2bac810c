"""A frame's placement and Jacobian on a chain of one-DoF joints, compiled into the IK loop.

Pinocchio is the kinematic model: :class:`SerialChain` reads, through the model's public
attributes (``parents``, ``jointPlacements``, ``joints``, ``frames``), each joint's parent, its
placement in the parent joint's frame, its type and axis, and the tracked frame's placement in
its joint's frame. The compiled step (``ifrecon/ik/_ik.c``, ``frame_kinematics``) then
evaluates the same product of exponentials inside its loops, so a whole trajectory can be
tracked without returning to Python between samples (see :mod:`ifrecon.ik.path_tracking`);
:func:`evaluate` calls it once. Every result is tested against
``pin.computeFrameJacobian`` and ``pin.updateFramePlacement`` (``tests/ik/test_chain.py``, to
1e-12 at random configurations of every shipped robot).

Why not call Pinocchio from the loop: from Python its two frame Jacobians cost ≈ 2.5 µs of a
step, and the Python loop around each step another ≈ 20 µs (``tools/bench_ik.py``,
``tools/bench_e2e.py``); the compiled kinematics take ≈ 0.7 µs for both.

Supported joints: revolute (about x, y, z or any unit axis; bounded or continuous, the latter
as Pinocchio's (cos θ, sin θ) pair) and prismatic (x, y, z or any axis). A model with any other
joint has no :class:`SerialChain`; the IK then steps through Pinocchio.

Units: angles [rad], positions [m].
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ifrecon.ik import _ik

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

# joint kinds: revolute about any axis, about the joint frame's x, y or z axis, prismatic
REVOLUTE, REVOLUTE_X, REVOLUTE_Y, REVOLUTE_Z, PRISMATIC = 0, 1, 2, 3, 4
_AXES = {"X": ((1.0, 0.0, 0.0), REVOLUTE_X), "Y": ((0.0, 1.0, 0.0), REVOLUTE_Y),
         "Z": ((0.0, 0.0, 1.0), REVOLUTE_Z)}
# Pinocchio's one-DoF joint models by short name: (kind, axis or None for "read .axis")
_JOINTS: dict[str, tuple[int, tuple[float, float, float] | None]] = {
    **{f"JointModelR{a}": (k, v) for a, (v, k) in _AXES.items()},
    **{f"JointModelRUB{a}": (k, v) for a, (v, k) in _AXES.items()},
    **{f"JointModelP{a}": (PRISMATIC, v) for a, (v, _) in _AXES.items()},
    "JointModelRevoluteUnaligned": (REVOLUTE, None),
    "JointModelRevoluteUnboundedUnaligned": (REVOLUTE, None),
    "JointModelPrismaticUnaligned": (PRISMATIC, None),
}


class SerialChain(NamedTuple):
    """The arrays :func:`frame_kinematics` evaluates, for joints 1 … nj−1 of a model.

    Index 0 is Pinocchio's universe joint (identity, no motion).

    Attributes:
        parent: Parent joint of each joint (nj,).
        rotation: Rotation of each joint's placement in its parent's frame (nj, 3, 3).
        translation: Translation of that placement [m] (nj, 3).
        axis: Unit motion axis in the joint's own frame (nj, 3).
        kind: :data:`REVOLUTE` (any axis), :data:`REVOLUTE_X`, ``_Y``, ``_Z`` (about that
            axis of the joint's frame) or :data:`PRISMATIC` (nj,).
        idx_q: First configuration index of each joint (nj,).
        cos_sin: 1 where the joint's configuration is a (cos θ, sin θ) pair (nj,).
        idx_v: Jacobian column of each joint (nj,).
        support: 1 for the joints between the frame and the universe (nj,).
        frame_joint: The frame's parent joint.
        frame_rotation: Rotation of the frame in its joint's frame (3, 3).
        frame_translation: Its translation [m] (3,).
        world_rotation: Scratch: each joint's world rotation (nj, 3, 3); entry 0 stays I.
        world_translation: Scratch: each joint's world position [m] (nj, 3).
    """

    parent: I64
    rotation: F64
    translation: F64
    axis: F64
    kind: I64
    idx_q: I64
    cos_sin: I64
    idx_v: I64
    support: I64
    frame_joint: int
    frame_rotation: F64
    frame_translation: F64
    world_rotation: F64
    world_translation: F64

    @classmethod
    def of(cls, model: Any, frame_id: int) -> SerialChain | None:
        """The chain of Pinocchio ``model`` up to frame ``frame_id``, or None if unsupported."""
        nj = int(model.njoints)
        parent = np.zeros(nj, dtype=np.int64)
        rotation = np.tile(np.eye(3), (nj, 1, 1))
        translation = np.zeros((nj, 3))
        axis = np.zeros((nj, 3))
        kind = np.zeros(nj, dtype=np.int64)
        idx_q = np.zeros(nj, dtype=np.int64)
        cos_sin = np.zeros(nj, dtype=np.int64)
        idx_v = np.zeros(nj, dtype=np.int64)
        for j in range(1, nj):
            joint = model.joints[j]
            spec = _JOINTS.get(joint.shortname())
            if spec is None or joint.nv != 1:
                return None
            kind[j], fixed = spec
            a = np.asarray(joint.extract().axis, dtype=float) if fixed is None else \
                np.array(fixed)
            norm = float(np.linalg.norm(a))
            if not norm > 0:
                return None
            axis[j] = a / norm
            parent[j] = int(model.parents[j])
            if parent[j] >= j:  # Pinocchio orders parents first; anything else is not a tree
                return None
            placement = model.jointPlacements[j]
            rotation[j], translation[j] = placement.rotation, placement.translation
            idx_q[j], idx_v[j] = int(joint.idx_q), int(joint.idx_v)
            cos_sin[j] = int(joint.nq == 2)
        frame = model.frames[frame_id]
        support = np.zeros(nj, dtype=np.int64)
        j = int(frame.parentJoint)
        while j > 0:
            support[j] = 1
            j = int(parent[j])
        return cls(parent, rotation, translation, axis, kind, idx_q, cos_sin, idx_v, support,
                   int(frame.parentJoint), np.ascontiguousarray(frame.placement.rotation),
                   np.ascontiguousarray(frame.placement.translation),
                   np.tile(np.eye(3), (nj, 1, 1)), np.zeros((nj, 3)))


def evaluate(chain: SerialChain, q: F64, local: bool, nv: int) -> tuple[F64, F64, F64]:
    """Placement (p [m], R) and Jacobian (6, nv) of the chain's frame at ``q`` (nq,).

    The Jacobian's rows are [linear [m/rad]; angular] and it is expressed like
    ``pin.computeFrameJacobian`` with ``LOCAL`` (the frame's own axes) when ``local``, else
    ``LOCAL_WORLD_ALIGNED`` (world axes, at the frame's origin).
    """
    p, R, J = np.zeros(3), np.zeros((3, 3)), np.zeros((6, nv))
    _ik.frame_kinematics(tuple(chain), np.ascontiguousarray(q, dtype=float), local, nv, p, R, J)
    return p, R, J
