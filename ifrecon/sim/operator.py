"""Simulated users who teleoperate the arm through a limited interface.

An operator wants to reach each waypoint of a task but can command only what the current
control mode allows, and it behaves like a person doing so:

* **sip/puff** — a soft puff or sip moves the one active dimension at a constant speed, plus
  or minus; a hard puff or sip cycles the mode up or down, passing through the modes in
  between (each shown for a sample or, now and then, a few). The operator reacts late: it
  stops a few hundred milliseconds after the target is reached, overshoots and corrects,
  finishes small errors with short taps, and pauses after every mode switch.
* **joystick** — a continuous 2-D deflection, proportional to the remaining error and
  saturated, that ramps up over about 0.1 s, with a little tremor; a button cycles the modes
  forward. Sometimes it moves one axis at a time although both are available (a habit the
  paper's Figure 3 discusses).

Commands are twists in the robot's base frame; the arm executes them through the IK stage
(:mod:`ifrecon.sim.simulate`). Everything random comes from one seeded generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ifrecon.core.interface import DIMENSIONS, Interface

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class OperatorModel:
    """How fast and how carefully the simulated user drives.

    Attributes:
        linear_speed: Sip/puff speed, joystick full deflection, translation [m/s].
        angular_speed: The same for rotation [rad/s].
        gripper_rate: Gripper command rate [1/s].
        reaction: Range of reaction delays [s].
        pause: Range of pauses after a mode switch and between moves [s].
        joystick_gain: Error [s of full speed] at which the joystick is fully deflected.
        ramp: Joystick first-order ramp time constant [s].
        tremor: Joystick deflection noise (share of full deflection).
        habit: Chance per joystick move of driving one axis at a time.
        long_dwell: Chance that a mode passed while cycling shows for 2-3 samples.
        pace: Standard deviation of the log of the operator's pace from one attempt to the
            next (speeds and pauses scale together): a person is faster in one
            demonstration than in another.
        slip: Chance per sip/puff move of first blowing the wrong way (a sip for a puff) for a
            reaction time before noticing it — a common sip/puff error.
        perception: Standard deviations [m], [rad] of how far off a person judges the tool
            to be when it is at a pose (per axis, drawn for each waypoint and held while
            driving to it): the operator stops where the tool looks right, so a precise pose
            is sometimes missed — the attempt's failure emerges from it.
        aim: Standard deviation [rad] of the direction a 2-D joystick is pushed in, about the
            intended one, drawn anew for each push: a person rarely pushes a stick exactly
            along the axis or diagonal they mean, drifts across and corrects later.
    """

    linear_speed: float = 0.05
    angular_speed: float = 0.30
    gripper_rate: float = 1.0
    reaction: tuple[float, float] = (0.15, 0.35)
    pause: tuple[float, float] = (0.25, 0.6)
    joystick_gain: float = 0.35
    ramp: float = 0.1
    tremor: float = 0.03
    habit: float = 0.3
    long_dwell: float = 0.1
    aim: float = 0.0
    slip: float = 0.0
    pace: float = 0.0
    perception: tuple[float, float] = (0.0, 0.0)


OPERATORS: dict[str, OperatorModel] = {
    # fitted by tools/fit_operator.py (--attempts 4 --rounds 2) to the raw rows of the paper's
    # Tables 2-3 on the xArm7; the README's simulator section lists them
    "sip-puff": OperatorModel(linear_speed=0.0957, angular_speed=0.55, reaction=(0.2, 0.45),
                              pause=(0.131, 0.298), slip=0.2, pace=0.1,
                              perception=(0.0012, math.radians(0.5))),
    "joystick": OperatorModel(linear_speed=0.0863, angular_speed=0.416, joystick_gain=0.331,
                              aim=0.46, pace=0.1, perception=(0.0012, math.radians(0.5))),
}
"""The operator of each built-in interface, fitted to the paper's raw demonstrations
(:mod:`ifrecon.sim.calibration`); other interfaces get the default :class:`OperatorModel`."""


def operator_model(interface: Interface) -> OperatorModel:
    """The fitted operator of ``interface`` (by name), else the default one."""
    return OPERATORS.get(interface.name, OperatorModel())


class Operator:
    """Turns "where I want the tool" into the interface commands a person would issue.

    The simulator calls :meth:`plan` with the current pose error; the operator returns the
    next command chunk: a list of ``(mode, twist (6,), gripper_rate)`` per sample.
    """

    def __init__(self, interface: Interface, rng: np.random.Generator,
                 model: OperatorModel | None = None, dt: float = 0.01) -> None:
        self.interface = interface
        self.rng = rng
        self.m = model or operator_model(interface)
        self.dt = dt
        self.mode = 1
        self.joystick = interface.max_dimensions > 1
        self._u = np.zeros(6)
        self._mode_of = {d: next(k for k, dims in enumerate(interface.modes, start=1)
                                 if d in dims) for d in DIMENSIONS}
        self.pace = float(rng.lognormal(0.0, self.m.pace)) if self.m.pace > 0 else 1.0
        self._speed = self.pace * np.array([self.m.linear_speed] * 3 +
                                           [self.m.angular_speed] * 3)
        self.stuck: set[int] = set()  # dimensions the arm would not move along just now
        self.last_dim: int | None = None

    def misjudgement(self) -> F64:
        """How far off the operator will judge the tool at the next waypoint.

        (dx, dy, dz [m], rotation vector [rad]): it drives until the error it sees, not the
        true one, is within tolerance.
        """
        sp, sa = self.m.perception
        if sp <= 0 and sa <= 0:
            return np.zeros(6)
        return np.r_[self.rng.normal(0.0, sp, 3), self.rng.normal(0.0, sa, 3)]

    def _ticks(self, seconds: tuple[float, float]) -> int:
        return max(1, round(self.rng.uniform(*seconds) / (self.pace * self.dt)))

    def switch_to(self, target: int) -> list[tuple[int, F64, float]]:
        """Samples of a mode switch: the cycling transients, then a pause in the new mode."""
        out: list[tuple[int, F64, float]] = []
        if target == self.mode:
            return out
        n = self.interface.n_modes
        up = (target - self.mode) % n
        down = (self.mode - target) % n
        step = 1 if (self.joystick or up <= down) else -1  # the joystick button cycles forward
        k = self.mode
        while True:
            k = (k - 1 + step) % n + 1
            if k == target:
                break
            dwell = int(self.rng.integers(2, 4)) if self.rng.random() < self.m.long_dwell else 1
            out += [(k, np.zeros(6), 0.0)] * dwell
        self.mode = target
        self._u[:] = 0.0
        out += [(target, np.zeros(6), 0.0)] * self._ticks(self.m.pause)
        return out

    def gripper(self, current: float, goal: float) -> list[tuple[int, F64, float]]:
        """Switch to the gripper mode and puff/sip until the gripper reaches ``goal``."""
        out = self.switch_to(self._mode_of["g"])
        rate = math.copysign(self.m.gripper_rate, goal - current)
        n = math.ceil(abs(goal - current) / (self.m.gripper_rate * self.dt))
        out += [(self.mode, np.zeros(6), rate)] * n
        out += [(self.mode, np.zeros(6), 0.0)] * self._ticks(self.m.pause)
        return out

    def choose(self, error: F64, tolerance: F64) -> int | None:
        """Pick the pose dimension to fix next.

        Returns:
            The dimension with the largest error relative to its tolerance, or None when
            every dimension is within tolerance.
        """
        ratio = np.abs(error) / tolerance
        if ratio.max() <= 1.0:
            return None
        # a person who sees the arm refuse one direction tries another first
        order = [int(i) for i in np.argsort(-ratio) if ratio[i] > 1.0]
        # and finishes what the current mode can still do before switching (a switch costs a
        # hard puff or a button and a pause)
        here = {DIMENSIONS.index(d) for d in self.interface.modes[self.mode - 1] if d != "g"}
        order = [i for i in order if i in here] + [i for i in order if i not in here]
        for i in order:
            if i not in self.stuck:
                return i
        self.stuck.clear()
        return order[0]

    def progress(self, before: F64, after: F64) -> None:
        """Tell the operator what its last command achieved (pose errors before and after)."""
        d = self.last_dim
        if d is None:
            return
        if abs(after[d]) >= 0.99 * abs(before[d]):
            self.stuck.add(d)
        else:
            self.stuck.discard(d)
            if len(self.stuck) and np.abs(after).sum() < np.abs(before).sum():
                self.stuck.clear()

    def sip_puff(self, error: F64, tolerance: F64, dim: int) -> list[tuple[int, F64, float]]:
        """Commands that drive dimension ``dim`` toward zero error, as a sip/puff user would."""
        out = self.switch_to(self._mode_of[DIMENSIONS[dim]])
        e = float(error[dim])
        v = self._speed[dim]
        twist = np.zeros(6)
        twist[dim] = math.copysign(v, e)
        reaction = self._ticks(self.m.reaction)
        if self.m.slip > 0 and abs(e) > 5 * tolerance[dim] and self.rng.random() < self.m.slip:
            wrong = np.zeros(6)
            wrong[dim] = -twist[dim]
            out += [(self.mode, wrong, 0.0)] * self._ticks(self.m.reaction)
            out += [(self.mode, np.zeros(6), 0.0)] * self._ticks((0.05, 0.25))
            return out  # the error is now larger; the next move starts from what the arm did
        need = abs(e) / (v * self.dt)
        if need > 2 * reaction:
            # a long puff: the user lets go a reaction time after the target: overshoot
            n = round(need) + int(self.rng.integers(-reaction // 2, reaction + 1))
        else:
            # a short tap, judged by eye
            n = max(1, round(need * self.rng.uniform(0.7, 1.2)))
        out += [(self.mode, twist.copy(), 0.0)] * n
        out += [(self.mode, np.zeros(6), 0.0)] * self._ticks((0.05, 0.25))
        return out

    def joystick_chunk(self, error: F64, tolerance: F64, dim: int, habit: bool
                       ) -> list[tuple[int, F64, float]]:
        """About 0.3 s of proportional joystick deflection in the mode of ``dim``."""
        out = self.switch_to(self._mode_of[DIMENSIONS[dim]])
        dims = [DIMENSIONS.index(d) for d in self.interface.modes[self.mode - 1] if d != "g"]
        active = [dim] if habit else dims
        want = np.zeros(6)
        for i in active:
            want[i] = np.clip(error[i] / (self._speed[i] * self.m.joystick_gain), -1.0, 1.0)
            if abs(error[i]) <= 0.5 * tolerance[i]:
                want[i] = 0.0
        if self.m.aim > 0 and len(dims) == 2:  # the stick pushed a little off the intent
            a, b = dims
            th = self.rng.normal(0.0, self.m.aim)
            c, s = math.cos(th), math.sin(th)
            want[a], want[b] = (np.clip(c * want[a] - s * want[b], -1.0, 1.0),
                                np.clip(s * want[a] + c * want[b], -1.0, 1.0))
        alpha = self.dt / self.m.ramp
        for _ in range(30):
            self._u += alpha * (want - self._u)
            noise = self.rng.normal(0.0, self.m.tremor, 6) * (np.abs(self._u) > 1e-3)
            u = np.zeros(6)
            u[dims] = np.clip(self._u[dims] + noise[dims], -1.0, 1.0)
            out.append((self.mode, u * self._speed, 0.0))
        return out

    def drive(self, error: F64, tolerance: F64, habit: bool) -> list[tuple[int, F64, float]]:
        """The next command chunk toward the waypoint (empty when it is reached)."""
        dim = self.choose(error, tolerance)
        self.last_dim = dim
        if dim is None:
            self._u[:] = 0.0
            return []
        if self.joystick:
            return self.joystick_chunk(error, tolerance, dim, habit)
        return self.sip_puff(error, tolerance, dim)
