"""The demonstration data model: one recorded (or lifted) end-effector trajectory."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ifrecon.core.interface import DIMENSIONS, Interface, load_interface
from ifrecon.exceptions import BadDemonstration, BadParameter, plain

QUATERNION_ORDER = ("qx", "qy", "qz", "qw")
"""Quaternions are scalar-last: (x, y, z, w)."""

NORM_TOLERANCE = 1e-3
"""Quaternions whose norm is within this of 1 are renormalised; others are rejected."""

GRIPPER_SLACK = 1e-9
"""Gripper values may exceed [0, 1] by this much (rounding) and are clipped."""

LIFTED_MODE = 0
"""Mode index of a lifted sample that moves the dimensions of several modes at once."""


def _first_bad(bad: NDArray[np.bool_]) -> int:
    return int(np.flatnonzero(bad.reshape(len(bad), -1).any(axis=1))[0])


def _reject(bad: NDArray[np.bool_], name: str, found: Callable[[int], str], expected: str
            ) -> None:
    """Raise for the first row where ``bad`` holds, describing it with ``found(row)``."""
    if bad.any():
        row = _first_bad(bad)
        raise BadDemonstration(name, row, found(row), expected)


def _numbers(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """A float copy of ``value``, or :class:`BadDemonstration` naming the field.

    An array a demonstration already holds (float64, read-only, owning its memory: what
    ``_set`` leaves) is shared, not copied: ``with_`` then costs no copy of the fields it
    keeps (an hour at 100 Hz is ≈ 30 MB a copy). Nothing can write to it through either.
    """
    if isinstance(value, np.ndarray) and value.dtype == np.float64 \
            and not value.flags.writeable and value.flags.owndata:
        return value
    try:
        return np.array(value, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as err:
        raise BadDemonstration(name, None, f"non-numeric {type(value).__name__} ({err})",
                               "numbers") from err


def _described(value: Any) -> str:
    """``value`` with its type, for a message about a value of the wrong type."""
    return "None" if value is None else f"{type(value).__name__} {plain(value)}"


def _float_array(name: str, value: ArrayLike, shape_tail: tuple[int, ...]) -> NDArray[np.float64]:
    arr = _numbers(name, value)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        want = "(N" + "".join(f", {n}" for n in shape_tail) + ")"
        raise BadDemonstration(name, None, f"shape {arr.shape}", f"shape {want}")
    _reject(~np.isfinite(arr), name, lambda r: f"{arr[r].tolist()}", "finite values")
    return arr


def _rows(name: str, value: ArrayLike, tail: tuple[int, ...], n: int) -> NDArray[np.float64]:
    arr = _float_array(name, value, tail)
    if len(arr) != n:
        raise BadDemonstration(name, None, f"{len(arr)} rows", f"{n} rows, as 'time'")
    return arr


def validate_pose_fields(time: ArrayLike, position: ArrayLike, orientation: ArrayLike,
                         clearance: ArrayLike | None = None, joints: ArrayLike | None = None
                         ) -> dict[str, NDArray[np.float64] | None]:
    """Validated float copies of the timed-pose fields (those of :class:`Demonstration`).

    Shared by :class:`Demonstration` and :class:`~ifrecon.core.trajectory.PoseTrajectory`, so that
    both accept and refuse the same values. Shapes, units and rules are those of the
    :class:`Demonstration` attributes of the same names; near-unit quaternions are
    renormalised.

    Returns:
        ``time``, ``position``, ``orientation``, ``clearance`` and ``joints`` by name (None
        where not given), as new writable arrays.

    Raises:
        BadDemonstration: the first bad field, without a source (the caller adds it).
    """
    t = _float_array("time", time, ())
    n = len(t)
    if n < 2:
        raise BadDemonstration("time", None, f"{n} sample(s)", "at least 2 samples")
    _reject(np.r_[False, np.diff(t) <= 0], "time",
            lambda r: f"{plain(t[r])} after {plain(t[r - 1])}", "strictly increasing time [s]")
    out: dict[str, NDArray[np.float64] | None] = {
        "time": t, "position": _rows("position", position, (3,), n)}

    quat = _rows("orientation", orientation, (4,), n)
    # Screen first: a squared norm within 1e-13 of 1, however its four terms are summed
    # (they differ by a few 1e-16), puts the norm within 1e-13 of 1, inside both limits
    # below. Only if some row fails the screen are the norms computed as they are checked
    # (np.linalg.norm costs three times the screen on an hour of data).
    if not (np.abs(np.einsum("ij,ij->i", quat, quat) - 1.0) < 1e-13).all():
        norm = np.linalg.norm(quat, axis=1)
        _reject(np.abs(norm - 1.0) > NORM_TOLERANCE, "orientation",
                lambda r: f"quaternion {quat[r].tolist()} of norm {norm[r]:.6g}",
                f"a unit quaternion (x, y, z, w), norm within {NORM_TOLERANCE} of 1")
        # Leave unit-norm rows bit-for-bit alone so that save/load round trips are exact.
        drift = np.abs(norm - 1.0) > 1e-12
        if drift.any():
            if not quat.flags.writeable:  # a shared array (see _numbers): never in place
                quat = quat.copy()
            quat[drift] /= norm[drift, None]
    out["orientation"] = quat

    out["clearance"] = None
    if clearance is not None:
        clear = _numbers("clearance", clearance)
        if clear.shape != (n,):
            raise BadDemonstration("clearance", None, f"shape {clear.shape}", f"shape ({n},)")
        _reject(np.isnan(clear), "clearance", lambda r: "NaN", "a distance [m] or +inf")
        out["clearance"] = clear
    out["joints"] = None
    if joints is not None:
        angles = _numbers("joints", joints)
        want = "shape (N, n): one row of n ≥ 1 joint angles [rad] per sample"
        if angles.ndim != 2 or angles.shape[1] < 1:
            raise BadDemonstration("joints", None, f"shape {angles.shape}", want)
        if len(angles) != n:
            raise BadDemonstration("joints", None, f"{len(angles)} rows", f"{n} rows, as 'time'")
        _reject(~np.isfinite(angles), "joints", lambda r: f"{angles[r].tolist()}",
                "finite joint angles [rad]")
        out["joints"] = angles
    return out


@dataclass(frozen=True, eq=False)
class Demonstration:
    """A trajectory of end-effector poses with the control mode active at each sample.

    All arrays are copied on construction and made read-only, so the caller's arrays are never
    modified and a ``Demonstration`` never changes after it is built.

    Attributes:
        time: Sample times [s], shape (N,), strictly increasing, N ≥ 2.
        position: Tool position in the robot base frame [m], shape (N, 3).
        orientation: Tool orientation as unit quaternions (x, y, z, w), shape (N, 4). Norms
            within 1e-3 of 1 are renormalised; others are rejected.
        gripper: Gripper command in [0, 1] (0 open, 1 closed), shape (N,).
        mode: Control mode, 1-based index into ``interface.modes``, shape (N,). In a lifted
            demonstration, 0 marks samples that move the dimensions of several modes at once;
            their ``mask`` says which.
        interface: The control-mode paradigm the demonstration was recorded with.
        mask: Control-mode mask, shape (N, 7) booleans over
            :data:`~ifrecon.core.interface.DIMENSIONS`.
            Derived from ``mode`` and ``interface`` when omitted; required where a mode is 0.
        clearance: Distance from the tool to the nearest obstacle [m], shape (N,), optional
            (the paper's world state). Negative values mean penetration.
        joints: Joint angles [rad], shape (N, n), optional.
        robot: Name of the robot the demonstration ran on, optional.
        source: Where it came from (a file path), optional; used in error messages.
        task: The simulated task it records (a task name of :mod:`ifrecon.sim`, e.g.
            ``"pour"``), optional: it tells the LeRobot export which objects to place in
            ``observation.environment_state``. None for a recording.
        scene: The scene file of its obstacles, as its file records it (``# scene:``): a
            path relative to the demonstration file's folder (or absolute), optional; see
            :func:`~ifrecon.robot.scene.recorded_scene`. ``ifrecon simulate`` writes one.
    """

    # Annotated as any ndarray so that callers may pass float or int arrays; after
    # construction the dtypes are those the docstring states.
    time: NDArray[Any]
    position: NDArray[Any]
    orientation: NDArray[Any]
    gripper: NDArray[Any]
    mode: NDArray[Any]
    interface: Interface
    mask: NDArray[Any] = None  # type: ignore[assignment]
    clearance: NDArray[Any] | None = None
    joints: NDArray[Any] | None = None
    robot: str | None = None
    source: str | None = None
    task: str | None = None
    scene: str | None = None

    def __post_init__(self) -> None:
        try:
            self._validate()
        except BadDemonstration as err:
            source = self.source if isinstance(self.source, str) else None
            raise err.located(source) from None

    def _set(self, name: str, value: Any) -> None:
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
        object.__setattr__(self, name, value)

    def _validate(self) -> None:
        # Anything else would reach load_interface as str(value) and be reported as an
        # unknown interface named, say, '5', which hides that the type is wrong.
        if not isinstance(self.interface, Interface | str | os.PathLike):
            raise BadDemonstration(
                "interface", None, _described(self.interface),
                "an Interface, a built-in interface name ('sip-puff', 'joystick') or the "
                "path of an interface TOML file")
        for name in ("robot", "source", "task", "scene"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, str):
                raise BadDemonstration(name, None, _described(value), "a str or None")
        interface = load_interface(self.interface)
        self._set("interface", interface)
        pose = validate_pose_fields(self.time, self.position, self.orientation, self.clearance,
                                    self.joints)
        for name, value in pose.items():
            self._set(name, value)
        n = len(self.time)

        def rows(name: str, value: ArrayLike, tail: tuple[int, ...]) -> NDArray[np.float64]:
            return _rows(name, value, tail, n)

        grip = rows("gripper", self.gripper, ())
        _reject((grip < -GRIPPER_SLACK) | (grip > 1.0 + GRIPPER_SLACK), "gripper",
                lambda r: plain(grip[r]), "a value in [0, 1]")
        if grip.min() < 0.0 or grip.max() > 1.0:  # within the slack: clipped, as a copy
            grip = np.clip(grip, 0.0, 1.0)
        self._set("gripper", grip)

        lo = LIFTED_MODE if self.mask is not None else 1
        given = self.mode
        if (isinstance(given, np.ndarray) and given.dtype.kind in "iu" and given.shape == (n,)
                and lo <= given.min() and given.max() <= interface.n_modes):
            # integers in range: what the checks below pass; one this class holds is shared
            shared = given.dtype == np.int64 and not given.flags.writeable \
                and given.flags.owndata
            mode = given if shared else given.astype(np.int64)
        else:
            mode_f = rows("mode", given, ())
            _reject(mode_f != np.round(mode_f), "mode", lambda r: plain(mode_f[r]),
                    "an integer mode index")
            lifted = " (0 only with an explicit mask)" if lo == 1 else ""
            # the range is checked on the numbers as given: 1e20 cast to int64 would wrap
            _reject((mode_f < lo) | (mode_f > interface.n_modes), "mode",
                    lambda r: plain(int(mode_f[r]) if abs(mode_f[r]) < 2**53 else mode_f[r]),
                    f"a mode of interface '{interface.name}' in {lo} … "
                    f"{interface.n_modes}{lifted}")
            mode = mode_f.astype(np.int64)
        self._set("mode", mode)

        if self.mask is None:
            mask = interface.mask(mode)  # a new array
        else:
            mask = np.array(self.mask, copy=True)
            if mask.shape != (n, len(DIMENSIONS)):
                raise BadDemonstration(
                    "mask", None, f"shape {mask.shape}", f"shape ({n}, {len(DIMENSIONS)})"
                )
            if mask.dtype != np.bool_:
                _reject(~np.isin(mask, (0, 1)), "mask", lambda r: f"{mask[r].tolist()}",
                        "0 or 1 values")
                mask = mask.astype(bool)
            single = mode != LIFTED_MODE
            wrong = mask != interface.mask(mode)
            wrong &= single[:, None]
            if wrong.any():  # a flat any() first: any(axis=1) over 7 columns is slow
                bad = wrong.any(axis=1)
                row = _first_bad(bad)
                _reject(bad, "mask",
                        lambda r: f"{mask[r].astype(int).tolist()} for mode {mode[r]}",
                        f"mode {mode[row]}'s dimensions {list(interface.modes[mode[row] - 1])}")
        self._set("mask", mask)

    def __len__(self) -> int:
        """Number of samples N."""
        return len(self.time)

    @property
    def duration(self) -> float:
        """Execution time t[N-1] - t[0] [s]."""
        return float(self.time[-1] - self.time[0])

    @property
    def is_lifted(self) -> bool:
        """True when some sample moves the dimensions of several modes at once (mode 0)."""
        return bool((self.mode == LIFTED_MODE).any())

    def with_(self, **changes: Any) -> Demonstration:
        """Return a validated copy with some fields replaced (``dataclasses.replace``)."""
        return replace(self, **changes)

    def equals(self, other: Demonstration) -> bool:
        """Exact equality of every array and metadata field."""

        def same(a: Any, b: Any) -> bool:
            if a is None or b is None:
                return a is b
            return bool(np.array_equal(a, b))

        return (
            same(self.time, other.time)
            and same(self.position, other.position)
            and same(self.orientation, other.orientation)
            and same(self.gripper, other.gripper)
            and same(self.mode, other.mode)
            and same(self.mask, other.mask)
            and same(self.clearance, other.clearance)
            and same(self.joints, other.joints)
            and self.interface == other.interface
            and self.robot == other.robot
            and self.task == other.task
            and self.scene == other.scene
        )


def require_demonstration(value: Any, name: str = "demo") -> Demonstration:
    """``value`` if it is a :class:`Demonstration`, else :class:`BadParameter` naming ``name``.

    A file path gets a hint to load it first, the commonest mistake.
    """
    if isinstance(value, Demonstration):
        return value
    if isinstance(value, str | os.PathLike):
        raise BadParameter(name, str(value), "a Demonstration, not a path: load the file "
                           "first with ifrecon.load(path)")
    raise BadParameter(name, value, f"a Demonstration (found {type(value).__name__}; "
                       "ifrecon.load(path) reads one from a file)")
