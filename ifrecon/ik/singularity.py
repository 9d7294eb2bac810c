"""Singularity measures and the JParse-style singularity-robust task (Guptasarma et al. 2025).

The 6×nv Jacobian mixes metres and radians, so its singular values are compared only after
the translational rows are divided by a characteristic length L (0.3 m by default): the
*scaled* Jacobian J̃ = diag(1/L·I₃, I₃) J. With J̃ = U Σ Vᵀ and threshold γ:

* the singularity measure is σ_min / σ_max of J̃ (1 = isotropic, 0 = singular);
* the manipulability is √det(J̃ J̃ᵀ) = ∏ σᵢ;
* JParse: the safety Jacobian J_s raises every σᵢ < γ σ_max to γ σ_max; the desired task
  motion e is replaced by (J_p J_p⁺ + Φ) e, which keeps its components along the well
  conditioned directions and scales those along each singular direction by
  φᵢ = (σᵢ / σ_max) / γ ≤ 1 (gain K = I in scaled units). Solving min ‖J_s Δθ − e'‖ then
  gives JParse's Δθ = J_s⁺ (J_p J_p⁺ + Φ) e: bounded, and still moving toward the target in
  every direction, slowly along the nearly singular ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ifrecon.ik.kernels import jparse, singular_values

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class SingularTask:
    """The task a QP step tracks, after the JParse treatment.

    Attributes:
        jacobian: J_s, the (scaled) Jacobian with small singular values raised (6, nv).
        target: e', the (scaled) desired task motion (6,).
        ratio: σ_min / σ_max of the scaled Jacobian.
        manipulability: ∏ σᵢ of the scaled Jacobian.
        singular: True when σ_min < γ σ_max (the JParse treatment changed the task).
    """

    jacobian: F64
    target: F64
    ratio: float
    manipulability: float
    singular: bool


def singular_task(J: F64, e: F64, gamma: float, s: F64 | None = None) -> SingularTask:
    """Apply the JParse treatment to a scaled Jacobian ``J`` (6, nv) and task motion ``e``.

    ``s`` may pass J's singular values (largest first) when the caller has them. The IK step
    runs the same compiled kernel (:func:`ifrecon.ik.kernels.jparse`) on its
    own buffers.
    """
    J = np.ascontiguousarray(J, dtype=float)
    e = np.ascontiguousarray(e, dtype=float)
    m = J.shape[0]
    if s is None:
        s = np.zeros(m)
        singular_values(J, s, np.eye(m))
    Js, es = np.zeros_like(J), np.zeros_like(e)
    singular = jparse(J, e, gamma, s, Js, es)
    smax = s[0]
    ratio = float(s[-1] / smax) if smax > 0 else 0.0
    return SingularTask(Js, es, ratio, float(np.prod(s)), singular)
