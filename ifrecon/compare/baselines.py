"""Smoothing baselines of the paper's Appendix A.1, for comparison with reconstruction.

Positions are filtered per axis. Orientations are filtered in the tangent space at the first
sample: each orientation becomes the rotation vector of q₀⁻¹ q_k (unwrapped along the path, so
turns past π stay continuous), the vectors are filtered, and the result is mapped back with the
exponential — every output orientation is a unit quaternion by construction. Time, gripper,
mode, mask and clearance are left as recorded (a smoothed demonstration takes as long as the
raw one, as in the paper's tables). Filters assume near-uniform sampling and use the median
sample interval as the sampling period.

SciPy's filters are imported by the function that uses them: ``scipy.signal`` alone takes
≈ 1 s to import, and ``import ifrecon`` must not pay it (issue 14).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ifrecon.core import quaternion as quat
from ifrecon.core.demonstration import Demonstration, require_demonstration
from ifrecon.core.params import integer_parameter, number_parameter
from ifrecon.exceptions import BadParameter, plain

F64 = NDArray[np.float64]


def _apply(demo: Demonstration, fn: Callable[[F64], F64]) -> Demonstration:
    q0 = demo.orientation[0]
    rel = quat.continuous(quat.multiply(quat.conjugate(q0)[None, :], demo.orientation))
    x = np.concatenate((demo.position, quat.log_unwrapped(rel)), axis=1)
    with np.errstate(over="ignore", invalid="ignore"):
        y = fn(x)
    if not np.isfinite(y).all():
        raise BadParameter("demonstration", demo.source or "(in memory)",
                           "poses the filter keeps finite (the smoothing overflowed: positions "
                           f"up to {plain(np.abs(demo.position).max())} m)")
    q = quat.multiply(q0[None, :], quat.exp(y[:, 3:]))
    return demo.with_(position=y[:, :3], orientation=quat.normalize(q), joints=None)


def butterworth(demo: Demonstration, order: int = 4, cutoff_hz: float = 2.0) -> Demonstration:
    """Zero-phase low-pass Butterworth filter (the paper's choice: order 4, cutoff 2 Hz).

    Args:
        demo: The demonstration.
        order: Filter order, an integer ≥ 1.
        cutoff_hz: Cut-off frequency [Hz]; must be above 0 and below half the sampling rate.

    Raises:
        BadParameter: ``order`` or ``cutoff_hz`` out of range.
    """
    demo = require_demonstration(demo)
    order = integer_parameter("order", order, "an integer ≥ 1", 1)
    with np.errstate(divide="ignore", over="ignore"):
        fs = 1.0 / float(np.median(np.diff(demo.time)))
    if not np.isfinite(fs):
        raise BadParameter("time", demo.source or "(in memory)",
                           f"sample intervals a filter can use (the median is "
                           f"{plain(float(np.median(np.diff(demo.time))))} s)")
    band = f"a frequency in (0, {fs / 2:g}) Hz (half the sampling rate of {fs:g} Hz)"
    cutoff_hz = number_parameter("cutoff_hz", cutoff_hz, band, above=0.0)
    if cutoff_hz >= fs / 2:
        raise BadParameter("cutoff_hz", cutoff_hz, band)
    from scipy import signal

    sos = signal.butter(order, cutoff_hz, fs=fs, output="sos")
    padlen = min(3 * (2 * len(sos) + 1), len(demo) - 1)
    return _apply(demo, lambda x: signal.sosfiltfilt(sos, x, axis=0, padlen=padlen))


def savitzky_golay(demo: Demonstration, window: int = 11, polyorder: int = 3) -> Demonstration:
    """Savitzky–Golay filter (the paper: window 11 samples, polynomial order 3).

    Args:
        demo: The demonstration.
        window: Window length [samples]: odd, above ``polyorder``, at most the samples.
        polyorder: Order of the fitted polynomials, an integer ≥ 0.

    Raises:
        BadParameter: ``window`` or ``polyorder`` out of range.
    """
    demo = require_demonstration(demo)
    polyorder = integer_parameter("polyorder", polyorder, "an integer ≥ 0", 0)
    window = integer_parameter("window", window,
                               f"an odd number of samples > polyorder={polyorder}", 1)
    if window % 2 == 0 or window <= polyorder:
        raise BadParameter("window", window, f"an odd number of samples > polyorder={polyorder}")
    if window > len(demo):
        raise BadParameter("window", window, f"at most the demonstration's {len(demo)} samples")
    from scipy import signal

    return _apply(demo, lambda x: signal.savgol_filter(x, window, polyorder, axis=0))


def bspline(demo: Demonstration, lam: float | None = None) -> Demonstration:
    """Cubic smoothing B-spline (degree 3, the paper's spline filter).

    Args:
        demo: The demonstration.
        lam: Smoothing weight, ≥ 0 (0 interpolates); None chooses it by generalised
            cross-validation per dimension.

    Raises:
        BadParameter: ``lam`` negative or not finite, or fewer than 5 samples.
    """
    demo = require_demonstration(demo)
    if lam is not None:
        lam = number_parameter("lam", lam, "a finite smoothing weight ≥ 0, or None", lowest=0.0)
    if len(demo) < 5:
        raise BadParameter("demo", len(demo), "at least 5 samples for a cubic smoothing spline")
    from scipy import interpolate

    t = demo.time
    return _apply(demo, lambda x: np.stack(
        [interpolate.make_smoothing_spline(t, x[:, i], lam=lam)(t) for i in range(x.shape[1])],
        axis=1))


BASELINES: dict[str, Callable[..., Demonstration]] = {
    "butterworth": butterworth,
    "savgol": savitzky_golay,
    "bspline": bspline,
}


def smooth(demo: Demonstration, method: str = "butterworth", **kwargs: Any) -> Demonstration:
    """Apply the named baseline (``butterworth``, ``savgol`` or ``bspline``).

    Raises:
        BadParameter: an unknown method, or a keyword the method does not take.
    """
    if not isinstance(method, str) or method not in BASELINES:
        raise BadParameter("method", method, f"one of {', '.join(BASELINES)}")
    fn = BASELINES[method]
    # A misspelt option would otherwise surface as Python's TypeError about the call.
    known = [n for n in inspect.signature(fn).parameters if n != "demo"]
    for name in kwargs:
        if name not in known:
            raise BadParameter(name, kwargs[name], f"an option of {method}: one of "
                               f"{', '.join(known)}")
    return fn(demo, **kwargs)
