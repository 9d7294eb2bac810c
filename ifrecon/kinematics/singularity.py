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
    """Apply the JParse treatment to a scaled Jacobian ``J`` and scaled task motion ``e``.

    ``s`` may pass J's singular values when the caller has them; the singular vectors are
    computed only when the treatment applies.
    """
    if s is None:
        s = np.asarray(np.linalg.svd(J, compute_uv=False), dtype=np.float64)
    smax = s[0]
    ratio = float(s[-1] / smax) if smax > 0 else 0.0
    manip = float(np.prod(s))
    floor = gamma * smax
    if s[-1] >= floor:
        return SingularTask(J, e, ratio, manip, False)
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    raised = np.maximum(s, floor)
    phi = np.minimum(1.0, s / floor)
    Js = (U * raised) @ Vt
    e2 = U @ (phi * (U.T @ e))
    return SingularTask(Js, e2, ratio, manip, True)
