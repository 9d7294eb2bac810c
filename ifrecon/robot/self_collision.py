"""``SelfCollisionModel``: contact between the arm's own bodies, and with the table plane.

**Bodies.** Every link with geometry in the URDF (collision, else visual — the Jaco's URDF has
only visual geometry), each mesh as its convex hull and each primitive (the Jaco's cylinders)
as it is; plus the **tool**, named :data:`TOOL`: a capsule for the gripper or hand, of radius
``tool_radius`` from the robot configuration, filling the span from the flange frame to the
tool frame (its rounded ends inside that span, so that it neither reaches back into the last
link nor past the tool centre point). The **table** (:data:`TABLE`) is the half-space below the
plane z = ``table`` [m] of the base frame; 0 is the plane the base stands on.

Convex hulls, not capsules: a hull holds its mesh, so hulls that do not touch prove that the
meshes do not, and it is the tightest convex body that does; a capsule around an L-shaped
link (the xArm7's link2 and link4) swells into space the link never fills, and reports
contacts that are not there. Coal's GJK distance between two hulls costs about 3 µs here; a
mesh-to-mesh distance, about 1 ms.

**Pairs.** Every pair of bodies that can move relative to each other, except those the robot's
SRDF disables (MoveIt's format, ``<disable_collisions link1=.. link2=.. reason=../>``). The
SRDF is ``<name>.srdf`` next to the robot's TOML file (``robots/xarm7.srdf``,
``robots/jaco2.srdf``), or the file given as ``srdf``; without one, only adjacent links (a
joint's parent and child) are exempt. The table is paired with every body whose height can
change: not the base, nor a first link that turns about the vertical.

**Contact.** The *gap* of a pair is the distance between its bodies minus ``padding`` [m]
(negative: they overlap, by coal's estimate of the depth). A gap of at most ``resolution``
[m] counts as contact.

**Along a path** (:meth:`SelfCollisionModel.along`), rows are not all measured. Between rows
the joints move along the straight joint-space segment, and no point of a body then moves
relative to another body by more than Σ_j |Δθ_j| · r_j, r_j a bound on how far from joint
j's axis the body reaches in any configuration (the links in between, plus the body's own
extent). A gap g measured at one place therefore holds (free, or in contact) until that sum,
the pair's *travel*, has grown by |g|. The next measurement is just before the first pair's
travel gets there (on the segment between two rows when no row is left before it), and every
pair is measured at each; a pair whose gap is within the resolution proves nothing and is
measured again at the next row. Every row and every motion between rows is so covered: a
contact is reported at the first place it is found, naming both bodies, and everything
before it is proven free. Distances of every pair at one configuration come from
``pinocchio.computeDistances``.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.heap import release_freed_memory
from ifrecon.core.untrusted import READ_ERRORS, is_file
from ifrecon.exceptions import BadInput, BadParameter, BadRobotConfig
from ifrecon.robot.model import Robot, pin
from ifrecon.robot.scene import robot_geometry

F64 = NDArray[np.float64]
TOOL = "tool"
"""Name of the body that stands for the gripper or hand (not a URDF link)."""
TABLE = "table"
"""Name of the table plane in pairs and contacts."""
PADDING = 0.005
"""Default padding [m]: bodies closer than this count as touching."""
RESOLUTION = 1e-4
"""Default resolution [m]: a gap at most this counts as contact."""
_GJK_TOLERANCE = 1e-8
_SLACK = 1e-5
"""[m] taken off every measured distance. With GJK's tolerance at 1e-8 (coal's default 1e-6
let distances exceed the gap that a separating plane through the nearest points proves by up
to 0.1 mm), 0.5 µm was the largest excess over 5,500 random placements of both arms' pairs."""


class Proximity(NamedTuple):
    """The closest pair of bodies at one configuration.

    Attributes:
        gap: Distance between the two bodies minus the padding [m]; ≤ 0 means contact.
        body1: Name of the first body (a link, :data:`TOOL` or :data:`TABLE`).
        body2: Name of the second body.
    """

    gap: float
    body1: str
    body2: str


@dataclass(frozen=True)
class Contact:
    """The first contact along a path.

    Attributes:
        row: The row in contact, or the row whose motion to the next one touches.
        fraction: Where between ``row`` and ``row + 1`` the contact is found, in [0, 1):
            0 at the row itself.
        body1: Name of the first body (:data:`TABLE` when it is the table).
        body2: Name of the second body.
        gap: The gap there [m] (distance minus padding; at most the model's resolution).
    """

    row: int
    fraction: float
    body1: str
    body2: str
    gap: float

    def __str__(self) -> str:
        where = f"at row {self.row}" if self.fraction == 0 else \
            f"between rows {self.row} and {self.row + 1} (at {self.fraction:.3f})"
        return f"{self.body1} touches {self.body2} {where}, gap {self.gap * 1000:.1f} mm"


@dataclass(frozen=True, eq=False)
class SelfCollisionPath:
    """Self-collision and table contact along a joint path.

    Attributes:
        pairs: The pairs checked, as (body1, body2) names.
        contact: The first contact along the path (at a row or between two), or None when
            the whole path, motions between rows included, is free.
        measured: Where all pairs were measured (C,), as path parameters: row i + f is the
            fraction f of the way from row i to row i + 1. The first and last rows are
            among them.
        gaps: The gaps measured there [m] (C, P), a column per pair.
    """

    pairs: tuple[tuple[str, str], ...]
    contact: Contact | None
    measured: F64
    gaps: F64
    _travel: F64 = field(repr=False)  # (C, P) each pair's travel [m] at the measurements
    _turned: _Turned = field(repr=False)  # how far each joint has turned [rad] by a row
    _rate: F64 = field(repr=False)  # (P, nv) the pairs' motion bounds [m/rad]

    @property
    def free(self) -> bool:
        """True when no row and no motion between rows is in contact."""
        return self.contact is None

    @property
    def evaluations(self) -> int:
        """At how many configurations all pairs were measured."""
        return len(self.measured)

    @cached_property
    def _bound(self) -> tuple[F64, NDArray[np.intp]]:
        if not len(self.measured):
            n = len(self._turned)
            return np.full(n, math.inf), np.zeros(n, dtype=np.intp)
        return _lower_bound(self.measured, self.gaps, self._travel, self._turned, self._rate)

    @property
    def clearance(self) -> F64:
        """Per row (N,), a lower bound [m] of the smallest gap over all pairs.

        The measured gap at the rows where the pairs were measured, what the motion bound
        proves at the others. Positive: the row is free. Zero or less: the row is in contact,
        or near enough to one that it is not proven free. Computed on first use (about
        0.2 s for an hour of rows).
        """
        return self._bound[0]

    @property
    def closest(self) -> NDArray[np.intp]:
        """Per row (N,), the index into :attr:`pairs` of the pair that gives the clearance."""
        return self._bound[1]


def srdf_for(robot: Robot) -> Path | None:
    """The SRDF file next to the robot's TOML file and named after the robot, if any."""
    path = robot.config.path
    if not path or not path.endswith(".toml"):
        return None
    srdf = Path(path).parent / f"{robot.name}.srdf"
    return srdf if is_file(srdf) else None


def disabled_pairs(srdf: Path, known: list[str], bodies: list[str]) -> list[tuple[str, str]]:
    """The ``disable_collisions`` pairs of an SRDF file.

    Args:
        srdf: The SRDF file.
        known: Names a pair may use (the model's frames: links with or without geometry).
        bodies: The names of the bodies with geometry, for the message.

    Raises:
        BadRobotConfig: the file cannot be read, is not XML, or names a link the model does
            not have (the message lists its bodies).
    """
    errors: tuple[type[Exception], ...] = (ET.ParseError, *READ_ERRORS)
    try:
        root = ET.parse(srdf).getroot()
    except errors as err:
        raise BadRobotConfig(str(srdf), f"cannot read SRDF: {str(err)[:200]}") from err
    names = set(known)
    out = []
    for item in root.iter("disable_collisions"):
        pair = (item.get("link1", ""), item.get("link2", ""))
        unknown = [name for name in pair if name not in names]
        if unknown:
            raise BadRobotConfig(str(srdf), f"disable_collisions names {unknown[0]!r}, which "
                                 f"the model has no link of. Bodies: {', '.join(bodies)}")
        out.append(pair)
    return out


def _length(name: str, value: Any, minimum: float = 0.0) -> float:
    """``value`` as a length [m] ≥ ``minimum`` (-inf: any finite length), or BadParameter."""
    if isinstance(value, bool) or not isinstance(value, int | float) \
            or not math.isfinite(value) or value < minimum:
        want = "a finite length [m]" if minimum == -math.inf else \
            f"a finite length ≥ {minimum:g} [m]"
        raise BadParameter(name, value, want)
    return float(value)


def _convex(geometry: Any) -> Any:
    """A mesh's convex hull (a coal ``Convex`` of the hull's vertices); a primitive as it is.

    Not the mesh's ``buildConvexRepresentation``: that hull keeps every vertex of the mesh,
    inner ones too, and GJK's hill-climbing support function then stops at inner vertices —
    distances came out up to 5 cm too large on the xArm7's links, against 2 µm with the
    hull's vertices alone (measured against a separating plane through the nearest points).
    """
    import coal

    if isinstance(geometry, coal.BVHModelBase):
        return coal.Convex.convexHull(list(np.asarray(geometry.vertices())), False, None)
    return geometry


def _points(geometry: Any) -> F64:
    """Points in ``geometry``'s frame [m] (n, 3) whose convex hull holds it."""
    import coal

    if isinstance(geometry, coal.ConvexBase):
        return np.asarray(geometry.points(), dtype=float)
    geometry.computeLocalAABB()
    lo, hi = np.asarray(geometry.aabb_local.min_), np.asarray(geometry.aabb_local.max_)
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)])
    out: F64 = np.where(corners == 1, hi, lo)
    return out


def _frame_with_z(axis: F64) -> F64:
    """A rotation whose z axis is the unit vector ``axis``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(axis, helper)
    x /= np.linalg.norm(x)
    return np.column_stack((x, np.cross(axis, x), axis))


class _Body(NamedTuple):
    name: str
    joint: int
    points: F64  # [m] (n, 3) in the parent joint's frame; their hull holds the body


class SelfCollisionModel:
    """Contact between a robot's links, its tool, its base and the table plane.

    Not thread-safe: it keeps one Pinocchio data and geometry data.

    Args:
        robot: The robot (URDF collision geometry, else visual; ``tool_radius`` for the tool).
        table: Height of the table plane in the base frame [m] (0: the plane the base stands
            on), or None for no table.
        padding: Distance [m] below which two bodies count as touching (≥ 0).
        srdf: SRDF file whose ``disable_collisions`` pairs are not checked (default: the
            robot's, :func:`srdf_for`; without one, adjacent links are not checked).
        resolution: A gap at most this [m] counts as contact (> 0). Where a path grazes a
            body, the pairs are measured at every row.

    Attributes:
        robot: The robot.
        pairs: The pairs checked, as (body1, body2) names; the table first in its pairs.
        srdf: The SRDF used, or None.
        table: The table height [m], or None.
        padding: The padding [m].
        resolution: The resolution [m].

    Raises:
        BadParameter: ``table``, ``padding`` or ``resolution`` is not a valid length.
        BadRobotConfig: a controlled joint is not revolute, the tool frame is not fixed to
            the flange's link, or the SRDF cannot be read or names an unknown link.
    """

    def __init__(self, robot: Robot, table: float | None = 0.0, padding: float = PADDING,
                 srdf: str | Path | None = None, resolution: float = RESOLUTION) -> None:
        import coal

        self.robot = robot
        self.table = None if table is None else _length("table", table, -math.inf)
        self.padding = _length("padding", padding)
        self.resolution = _length("resolution", resolution)
        if self.resolution == 0:
            raise BadParameter("resolution", resolution, "a finite length > 0 [m]")
        self.srdf = Path(srdf) if srdf is not None else srdf_for(robot)
        model = robot.model.copy()  # ours gets a body frame for the tool
        self._model, self._data = model, model.createData()
        axes = self._joint_axes()
        geom = pin.GeometryModel()
        bodies: list[_Body] = []

        def add(name: str, joint: int, frame: int, placement: Any, shape: Any) -> int:
            geom.addGeometryObject(pin.GeometryObject(name, joint, frame, placement, shape))
            if name == TABLE:  # unbounded, and fixed to the world: no points to bound
                bodies.append(_Body(TABLE, joint, np.zeros((0, 3))))
            else:
                pts = _points(shape) @ np.asarray(placement.rotation).T \
                    + np.asarray(placement.translation)
                bodies.append(_Body(model.frames[frame].name, joint, pts))
            return len(bodies) - 1

        for obj in robot_geometry(robot, ("collision", "visual")):
            add(obj.name, int(obj.parentJoint), int(obj.parentFrame), obj.placement,
                _convex(obj.geometry))
        joint, flange, capsule = self._tool_capsule()
        frame = model.addFrame(pin.Frame(TOOL, joint, robot.frame_id(robot.flange_frame),
                                         flange, pin.FrameType.BODY))
        if capsule is not None:
            add(TOOL, joint, frame, *capsule)
        geom.addAllCollisionPairs()  # leaves out pairs on one joint: they never move apart
        if self.srdf is not None:
            disabled_pairs(self.srdf, [f.name for f in model.frames],
                           sorted({b.name for b in bodies}))  # Pinocchio skips unknown names
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                pin.removeCollisionPairs(model, geom, str(self.srdf))
        else:
            for k in reversed(range(len(geom.collisionPairs))):
                cp = geom.collisionPairs[k]
                ja, jb = bodies[cp.first].joint, bodies[cp.second].joint
                if model.parents[ja] == jb or model.parents[jb] == ja:
                    geom.removeCollisionPair(cp)
        rates = {(cp.first, cp.second): self._rates(bodies[cp.first], bodies[cp.second], axes)
                 for cp in geom.collisionPairs}
        if self.table is not None:
            base = robot.to_world(pin.SE3.Identity())
            plane = add(TABLE, 0, 0, base, coal.Halfspace(np.array([0.0, 0.0, 1.0]),
                                                          self.table))
            up = np.asarray(base.rotation)[:, 2]
            for b in range(plane):
                rate = self._rates(bodies[plane], bodies[b], axes, up)
                if rate.any():  # else the body's height never changes: it stands on the base
                    geom.addCollisionPair(pin.CollisionPair(plane, b))
                    rates[plane, b] = rate
        order = [(cp.first, cp.second) for cp in geom.collisionPairs]
        self.pairs = tuple((bodies[a].name, bodies[b].name) for a, b in order)
        self._rate = np.array([rates[p] for p in order]).reshape(len(order), robot.nv)
        self._geom = geom
        self._gdata = pin.GeometryData(geom)
        for request in self._gdata.distanceRequests:
            request.gjk_tolerance = _GJK_TOLERANCE
        self._q = np.zeros(robot.nq)
        release_freed_memory()  # the meshes the hulls were built from (core/heap.py)

    # ---------------------------------------------------------------- construction
    def _joint_axes(self) -> list[F64]:
        """Unit rotation axis of every joint in its own frame; refuses other joints."""
        model, data = self._model, self._data
        pin.computeJointJacobians(model, data, pin.neutral(model))
        axes = [np.zeros(3)]
        for j in range(1, model.njoints):
            twist = pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL)[
                :, model.joints[j].idx_v]
            if abs(np.linalg.norm(twist[3:]) - 1) > 1e-9 or np.linalg.norm(twist[:3]) > 1e-9:
                raise BadRobotConfig(self.robot.config.path or self.robot.name,
                                     f"joint {model.names[j]!r} is not revolute; self-collision "
                                     "checking bounds the motion of revolute joints only")
            axes.append(np.array(twist[3:]))
        return axes

    def _tool_capsule(self) -> tuple[int, Any, tuple[Any, Any] | None]:
        """The flange's joint, its placement there, and the tool's (placement, capsule)."""
        import coal

        robot, model = self.robot, self._model
        flange = model.frames[robot.frame_id(robot.flange_frame)]
        tool = model.frames[robot.frame_id(robot.tool_frame)]
        if flange.parentJoint != tool.parentJoint:
            raise BadRobotConfig(robot.config.path or robot.name,
                                 f"tool frame {robot.tool_frame!r} is not fixed to the link of "
                                 f"the flange {robot.flange_frame!r}")
        a = np.asarray(flange.placement.translation)
        b = np.asarray(tool.placement.translation)
        length, radius = float(np.linalg.norm(b - a)), robot.config.tool_radius
        if radius <= 0 or length < 1e-9:
            return int(flange.parentJoint), flange.placement, None
        # its rounded ends inside flange..tool frame: not back into the last link's body,
        # and not past the tool centre point, which may come close to the table
        shape = coal.Capsule(radius, max(length - 2 * radius, 0.0))
        placement = pin.SE3(_frame_with_z((b - a) / length), 0.5 * (a + b))
        return int(flange.parentJoint), flange.placement, (placement, shape)

    def _chain(self, joint: int) -> list[int]:
        """The joints from the root down to ``joint`` (none for the base)."""
        out = []
        while joint:
            out.append(joint)
            joint = int(self._model.parents[joint])
        return out[::-1]

    def _reach(self, body: _Body, axes: list[F64]) -> dict[int, float]:
        """r_j [m] for each joint j that moves ``body``: how far its points may be from j's axis.

        For the body's own joint, the farthest point's distance from the axis. For a joint
        further up, the distance of the next joint's origin from the axis, plus the lengths
        of the links after it, plus the farthest point's distance from the body's joint.
        """
        chain = self._chain(body.joint)
        if not chain:
            return {}
        placements = self._model.jointPlacements
        own = float(np.max(np.linalg.norm(np.cross(axes[chain[-1]], body.points), axis=1)))
        out = {chain[-1]: own}
        below = float(np.max(np.linalg.norm(body.points, axis=1)))  # from the next origin
        for k in range(len(chain) - 2, -1, -1):
            j, child = chain[k], chain[k + 1]
            offset = np.asarray(placements[child].translation)
            out[j] = float(np.linalg.norm(np.cross(axes[j], offset))) + below
            below += float(np.linalg.norm(offset))
        return out

    def _rates(self, a: _Body, b: _Body, axes: list[F64], up: F64 | None = None) -> F64:
        """Per joint, a bound [m/rad] on how fast the pair's gap changes.

        A joint that moves both bodies leaves their distance alone; one that moves only one
        of them moves it by at most r_j per radian. With ``up`` (the table's normal in the
        world frame), only height counts: a joint fixed to the world whose axis is vertical
        changes no body's height.
        """
        out = np.zeros(self.robot.nv)
        ra, rb = self._reach(a, axes), self._reach(b, axes)
        if up is not None:
            pin.forwardKinematics(self._model, self._data, pin.neutral(self._model))
        for j in set(ra) ^ set(rb):
            r = ra.get(j, rb.get(j, 0.0))
            if up is not None and self._model.parents[j] == 0:
                axis = np.asarray(self._data.oMi[j].rotation) @ axes[j]
                r *= float(np.linalg.norm(np.cross(up, axis)))
            if r > 1e-12:
                out[self._model.joints[j].idx_v] = r
        return out

    # ---------------------------------------------------------------- one configuration
    def gaps(self, angles: F64) -> F64:
        """The gap [m] of every pair in :attr:`pairs` at joint angles (nv,) [rad].

        The gap is the distance between the pair's bodies minus the padding; ≤ 0 is contact.

        Raises:
            BadInput: ``angles`` are not nv finite numbers.
        """
        return self._gaps(self.robot.check_joints(angles, "SelfCollisionModel.gaps"))

    def at(self, angles: F64) -> Proximity:
        """The smallest gap [m] at joint angles (nv,) [rad], and the pair of bodies it is of.

        Raises:
            BadInput: ``angles`` are not nv finite numbers.
        """
        g = self._gaps(self.robot.check_joints(angles, "SelfCollisionModel.at"))
        if not len(g):
            return Proximity(math.inf, "", "")
        k = int(np.argmin(g))
        return Proximity(float(g[k]), *self.pairs[k])

    def moved_gap(self, gap: float, step: F64) -> float:
        """A lower bound [m] of the smallest gap after the joints move by ``step`` [rad] (nv,).

        From a configuration whose smallest gap is ``gap`` [m], along the straight
        joint-space segment: ``gap`` less the largest motion bound of any pair (each pair's
        bound [m/rad] times how far each joint turns).
        """
        if not len(self._rate):
            return math.inf
        return gap - float(np.max(self._rate @ np.abs(step)))

    def _gaps(self, angles: F64) -> F64:
        self.robot.q_into(angles, self._q)
        pin.computeDistances(self._model, self._data, self._geom, self._gdata, self._q)
        out = np.fromiter((r.min_distance for r in self._gdata.distanceResults), float,
                          len(self.pairs))
        out -= self.padding + _SLACK
        return out

    # ---------------------------------------------------------------- paths
    def along(self, joints: F64) -> SelfCollisionPath:
        """Self-collision and table contact along a joint path (N, nv) [rad].

        The motion between two rows is the straight joint-space segment. Continuous joints
        must be unwrapped (as :meth:`Robot.unwrap` leaves them): a jump of 2π between rows is
        taken as a full turn. The per-row :attr:`SelfCollisionPath.clearance` is computed
        when first read.

        Raises:
            BadInput: ``joints`` is not a path of nv finite joint angles per row.
        """
        path = self.robot.check_joints(joints, "SelfCollisionModel.along", path=True)
        if path.ndim != 2:
            raise BadInput(f"SelfCollisionModel.along(joints): found shape {path.shape}; "
                           f"expected a path of joint angles [rad] of shape (N, "
                           f"{self.robot.nv})")
        n = len(path)
        if n == 0 or not self.pairs:
            none = np.zeros((0, len(self.pairs)))
            return SelfCollisionPath(self.pairs, None, np.zeros(0), none, none,
                                     _Turned(path), self._rate)
        # how far each joint has turned [rad] up to a row: pair p's travel at the rows is
        # rate[p] @ turned
        turned = _Turned(path)
        t, gaps, travel = self._sweep(path, turned)
        contact = None
        touch = np.flatnonzero((gaps <= self.resolution).any(axis=1))
        if len(touch):
            c = int(touch[0])
            p = int(np.argmin(gaps[c]))
            row = math.floor(t[c])
            contact = Contact(row, float(t[c] - row), *self.pairs[p], float(gaps[c, p]))
        return SelfCollisionPath(self.pairs, contact, t, gaps, travel, turned, self._rate)

    def _sweep(self, path: F64, turned: _Turned) -> tuple[F64, F64, F64]:
        """Where the pairs are measured: path parameters (C,), gaps (C, P), travels (C, P).

        A gap g measured at travel s holds until the pair's travel reaches s + |g|, its
        frontier. The next measurement is at the last row before the first frontier of any
        pair, or at that frontier when it lies before the next row. A pair with a gap within
        the resolution has no frontier: the next measurement is at the next row at the
        latest. The last row is always measured, so that every row is bounded from both
        sides.
        """
        model, data, geom, gdata = self._model, self._data, self._geom, self._gdata
        results = gdata.distanceResults
        travel = _Travel(turned, self._rate)
        q, q_into = self._q, self.robot.q_into
        n, res, npairs = len(path), self.resolution, len(self.pairs)
        offset = self.padding + _SLACK
        ts: list[float] = []
        gs: list[F64] = []
        ss: list[F64] = []
        i, f = 0, 0.0  # measured at t = i + f
        while True:
            q_into(path[i] if f == 0.0 else path[i] + f * (path[i + 1] - path[i]), q)
            s = travel.at(i, f)
            pin.computeDistances(model, data, geom, gdata, q)
            g = np.fromiter((r.min_distance for r in results), float, npairs) - offset
            ts.append(i + f)
            gs.append(g)
            ss.append(s)
            if i == n - 1:
                break
            near = np.abs(g) <= res
            frontier = s + np.abs(g) - 1e-9  # 1 nm short: the travel's rounding is far smaller
            frontier[near] = math.inf
            cap = i + 1 if near.any() else n - 1
            j = travel.first_reached(frontier, i + 1, cap)
            if j is None:  # every pair holds up to the cap
                i, f = cap, 0.0
            elif j - 1 > i:  # the last row before a frontier
                i, f = j - 1, 0.0
            else:  # a frontier before the next row: measure there
                lo, hi = travel.at(i, 0.0), travel.at(i + 1, 0.0)
                reach = hi >= frontier
                f = max(float(np.min((frontier[reach] - lo[reach]) / (hi[reach] - lo[reach]))),
                        f)
        return np.array(ts), np.array(gs), np.array(ss)

    def __repr__(self) -> str:
        table = "off" if self.table is None else f"{self.table} m"
        return (f"SelfCollisionModel({self.robot.name!r}, {len(self.pairs)} pairs, table "
                f"{table}, padding {self.padding} m)")


class _Turned:
    """How far each joint has turned [rad] along a path by each row, computed a block at a time.

    ``turned[j, i]`` = Σ_{m ≤ i} |q[m, j] − q[m−1, j]| over the path's rows. An hour of rows
    held at once would take 20 MB; this holds the value at each block's first row and
    computes a block of rows when asked, always the same way (from the block's first row on),
    so that every route to a row gives the same float64.
    """

    BLOCK = 1 << 13

    def __init__(self, path: F64) -> None:
        self._path = path
        n = len(path)
        starts = np.zeros((path.shape[1], -(-n // self.BLOCK) + 1))
        for k in range(starts.shape[1] - 1):
            block = self._within(k)
            end = min((k + 1) * self.BLOCK, n - 1)  # the next block's first row, if any
            step = np.abs(path[end] - path[end - 1]) if end > k * self.BLOCK else 0.0
            starts[:, k + 1] = starts[:, k] + block[:, -1] + step
        self._starts = starts
        self._cached: tuple[int, F64] = (-1, np.zeros(0))

    def __len__(self) -> int:
        return len(self._path)

    def _within(self, k: int) -> F64:
        """How far each joint turns (nv, rows) from block k's first row to its rows."""
        a, b = k * self.BLOCK, min((k + 1) * self.BLOCK, len(self._path))
        out = np.zeros((self._path.shape[1], b - a))
        steps = np.abs(np.diff(self._path[a:b], axis=0).T)
        np.cumsum(steps, axis=1, out=out[:, 1:])
        return out

    def block(self, k: int) -> F64:
        """Block k's rows (nv, rows) [rad]; the last block asked for is kept."""
        if self._cached[0] != k:
            self._cached = (k, self._within(k) + self._starts[:, k:k + 1])
        return self._cached[1]

    def column(self, i: int) -> F64:
        """Row i (nv,) [rad]."""
        out: F64 = self.block(i // self.BLOCK)[:, i % self.BLOCK]
        return out

    def rows(self, a: int, b: int) -> F64:
        """Rows [a, b) (nv, b − a) [rad]."""
        b = min(b, len(self._path))
        first, last = a // self.BLOCK, (b - 1) // self.BLOCK
        if first == last:
            out: F64 = self.block(first)[:, a - first * self.BLOCK:b - first * self.BLOCK]
            return out
        parts = [self.block(k) for k in range(first, last + 1)]
        parts[0] = parts[0][:, a - first * self.BLOCK:]
        parts[-1] = parts[-1][:, :b - last * self.BLOCK]
        return np.concatenate(parts, axis=1)


class _Travel:
    """Each pair's travel [m] at the rows of a path (``rate @ turned``), a block at a time.

    An hour of rows for some 30 pairs would take 90 MB at once; a block takes 1 MB (half the
    8,192 rows it had: `reconstruct --robot` of that hour peaked 2.8 MiB lower, 214 MiB).
    """

    BLOCK = 1 << 12

    def __init__(self, turned: _Turned, rate: F64) -> None:
        self._turned, self._rate = turned, rate
        self._rate_t = np.ascontiguousarray(rate.T)
        self._start, self._width = 0, 0
        self._flat = np.empty(0)
        self._shift = np.zeros(len(rate))

    def at(self, i: int, f: float) -> F64:
        """Every pair's travel at t = i + f (rows; linear in between)."""
        c = self._turned.column(i)
        if f != 0.0:
            c = c + f * (self._turned.column(i + 1) - c)
        out: F64 = c @ self._rate_t
        return out

    def _load(self, row: int) -> None:
        """Hold one block of rows from ``row`` on."""
        block = _travels(self._rate, self._turned.rows(row, row + self.BLOCK))  # (pairs, rows)
        # the pairs' rows laid end to end, each lifted 1 m above the end of the one before:
        # one sorted array, in which one searchsorted call finds every pair's frontier
        span = block[:, -1] - block[:, 0] + 1.0
        self._shift = np.concatenate(([0.0], np.cumsum(span[:-1]))) - block[:, 0]
        self._flat = (block + self._shift[:, None]).ravel()
        self._start, self._width = row, block.shape[1]

    def first_reached(self, frontier: F64, start: int, stop: int) -> int | None:
        """The first row in [start, stop] where some pair's travel reaches its frontier.

        ``frontier`` (pairs,) lies above each pair's travel at the rows before ``start``
        (inf: never reached).
        """
        ahead = np.flatnonzero(np.isfinite(frontier))
        row = start
        while row <= stop:
            if not self._start <= row < self._start + self._width:
                self._load(row)
            width = self._width
            k = np.searchsorted(self._flat, frontier[ahead] + self._shift[ahead])
            k -= ahead * width  # each pair's first column at or above its frontier
            k = k[k < width]
            if len(k):
                j = max(self._start + int(max(k.min(), 0)), start)
                return j if j <= stop else None
            row = self._start + width
        return None


def _travels(rate: F64, turned: F64) -> F64:
    """``rate @ turned`` (pairs, rows): each pair's travel [m] at some rows.

    Summed joint by joint rather than by BLAS: OpenBLAS runs even these products (inner
    size 7) on several threads, and on a busy two-core machine waking them cost 12 ms a
    block of 8,192 rows (profiled), against about 1 ms so.
    """
    out: F64 = np.multiply(rate[:, :1], turned[0])
    term = np.empty_like(out)
    for j in range(1, rate.shape[1]):
        np.multiply(rate[:, j:j + 1], turned[j], out=term)
        out += term
    return out


def _lower_bound(t: F64, gaps: F64, travel: F64, turned: _Turned, rate: F64
                 ) -> tuple[F64, NDArray[np.intp]]:
    """Per row, the smallest gap [m] the measurements prove, and the pair it is of.

    A gap g measured at travel s bounds the pair's gap at travel x by g − |x − s|; each row
    takes the better bound of the measurements just before and after it. The measurements
    ``t`` (increasing, the first at row 0 and the last at the last row) come before row i
    when t_c ≤ i < t_(c+1), and after it when t_(c-1) < i ≤ t_c.
    """
    n = len(turned)
    before = np.repeat(np.arange(len(t)), np.diff(np.ceil(np.append(t, n))).astype(np.intp))
    after = np.repeat(np.arange(len(t)), np.diff(np.floor(t), prepend=-1.0).astype(np.intp))
    ahead = np.ascontiguousarray((gaps + travel).T)  # (pairs, measurements)
    behind = np.ascontiguousarray((gaps - travel).T)
    clearance = np.empty(n)
    closest = np.empty(n, dtype=np.intp)
    chunk = 1 << 14
    for a in range(0, n, chunk):  # (pairs, rows) blocks of a few MB
        b = min(a + chunk, n)
        x = _travels(rate, turned.rows(a, b))
        bound = np.take(ahead, before[a:b], axis=1)
        bound -= x
        x += np.take(behind, after[a:b], axis=1)
        np.maximum(bound, x, out=bound)
        closest[a:b] = np.argmin(bound, axis=0)
        clearance[a:b] = bound.min(axis=0)
    return clearance, closest


__all__ = ["PADDING", "RESOLUTION", "TABLE", "TOOL", "Contact", "Proximity",
           "SelfCollisionModel", "SelfCollisionPath", "disabled_pairs", "srdf_for"]
