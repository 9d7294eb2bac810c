"""The demonstration data model: one recorded (or lifted) end-effector trajectory."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ifrecon.exceptions import BadDemonstration
from ifrecon.interface import DIMENSIONS, Interface, load_interface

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


def _float_array(name: str, value: ArrayLike, shape_tail: tuple[int, ...]) -> NDArray[np.float64]:
    try:
        arr = np.array(value, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as err:
        raise BadDemonstration(name, None, f"non-numeric data ({err})", "numbers") from err
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        want = "(N" + "".join(f", {n}" for n in shape_tail) + ")"
        raise BadDemonstration(name, None, f"shape {arr.shape}", f"shape {want}")
    _reject(~np.isfinite(arr), name, lambda r: f"{arr[r].tolist()}", "finite values")
    return arr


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
        mask: Control-mode mask, shape (N, 7) booleans over :data:`~ifrecon.interface.DIMENSIONS`.
            Derived from ``mode`` and ``interface`` when omitted; required where a mode is 0.
        clearance: Distance from the tool to the nearest obstacle [m], shape (N,), optional
            (the paper's world state). Negative values mean penetration.
        joints: Joint angles [rad], shape (N, n), optional.
        robot: Name of the robot the demonstration ran on, optional.
        source: Where it came from (a file path), optional; used in error messages.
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

    def __post_init__(self) -> None:
        try:
            self._validate()
        except BadDemonstration as err:
            raise err.located(self.source) from None

    def _set(self, name: str, value: Any) -> None:
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
        object.__setattr__(self, name, value)

    def _validate(self) -> None:
        interface = load_interface(self.interface)
        self._set("interface", interface)
        time = _float_array("time", self.time, ())
        n = len(time)
        if n < 2:
            raise BadDemonstration("time", None, f"{n} sample(s)", "at least 2 samples")
        _reject(np.r_[False, np.diff(time) <= 0], "time",
                lambda r: f"{time[r]!r} after {time[r - 1]!r}", "strictly increasing time [s]")
        self._set("time", time)

        def rows(name: str, value: ArrayLike, tail: tuple[int, ...]) -> NDArray[np.float64]:
            arr = _float_array(name, value, tail)
            if len(arr) != n:
                raise BadDemonstration(name, None, f"{len(arr)} rows", f"{n} rows, as 'time'")
            return arr

        self._set("position", rows("position", self.position, (3,)))

        quat = rows("orientation", self.orientation, (4,))
        norm = np.linalg.norm(quat, axis=1)
        _reject(np.abs(norm - 1.0) > NORM_TOLERANCE, "orientation",
                lambda r: f"quaternion {quat[r].tolist()} of norm {norm[r]:.6g}",
                f"a unit quaternion (x, y, z, w), norm within {NORM_TOLERANCE} of 1")
        # Leave unit-norm rows bit-for-bit alone so that save/load round trips are exact.
        drift = np.abs(norm - 1.0) > 1e-12
        if drift.any():
            quat[drift] /= norm[drift, None]
        self._set("orientation", quat)

        grip = rows("gripper", self.gripper, ())
        _reject((grip < -GRIPPER_SLACK) | (grip > 1.0 + GRIPPER_SLACK), "gripper",
                lambda r: f"{grip[r]!r}", "a value in [0, 1]")
        self._set("gripper", np.clip(grip, 0.0, 1.0))

        mode_f = rows("mode", self.mode, ())
        _reject(mode_f != np.round(mode_f), "mode", lambda r: f"{mode_f[r]!r}",
                "an integer mode index")
        mode = mode_f.astype(np.int64)
        lo = LIFTED_MODE if self.mask is not None else 1
        lifted = " (0 only with an explicit mask)" if lo == 1 else ""
        _reject((mode < lo) | (mode > interface.n_modes), "mode", lambda r: f"{mode[r]}",
                f"a mode of interface '{interface.name}' in {lo} … {interface.n_modes}{lifted}")
        self._set("mode", mode)

        if self.mask is None:
            mask = interface.mask(mode).copy()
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
            bad = single & (mask != interface.mask(mode)).any(axis=1)
            row = _first_bad(bad) if bad.any() else 0
            _reject(bad, "mask", lambda r: f"{mask[r].astype(int).tolist()} for mode {mode[r]}",
                    f"mode {mode[row]}'s dimensions {list(interface.modes[mode[row] - 1])}")
        self._set("mask", mask)

        if self.clearance is not None:
            clear = np.array(self.clearance, dtype=np.float64, copy=True)
            if clear.shape != (n,):
                raise BadDemonstration("clearance", None, f"shape {clear.shape}", f"shape ({n},)")
            _reject(np.isnan(clear), "clearance", lambda r: "NaN", "a distance [m] or +inf")
            self._set("clearance", clear)
        if self.joints is not None:
            joints = _float_array("joints", self.joints, (np.shape(self.joints)[-1],))
            if len(joints) != n:
                raise BadDemonstration("joints", None, f"{len(joints)} rows", f"{n} rows")
            self._set("joints", joints)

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
        )
