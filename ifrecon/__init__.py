"""ifrecon: interface-aware reconstruction of assistive-robot demonstrations.

Public API: :class:`Demonstration`, :func:`load`, :func:`save`, :func:`reconstruct`,
:class:`Reconstruction`, :class:`ReconstructionParams`, :class:`Interface`,
:func:`load_interface`, the constraints, the smoothing baselines and the metrics.
"""

from ifrecon.constraints import Constraint, EnvironmentConstraint, TaskConstraint
from ifrecon.demonstration import Demonstration
from ifrecon.exceptions import BadDemonstration, BadInput, IfreconError
from ifrecon.filters import bspline, butterworth, savitzky_golay, smooth
from ifrecon.interface import DIMENSIONS, JOYSTICK, SIP_PUFF, Interface, load_interface
from ifrecon.io import load, save
from ifrecon.merge import MergeOutcome, Merger, PaperMerger
from ifrecon.metrics import compare, demo_metrics
from ifrecon.params import ReconstructionParams
from ifrecon.reconstruction import Reconstruction, reconstruct
from ifrecon.segment import Segment, segment_by_mode
from ifrecon.version import __version__ as __version__

# The robot-aware parts need the ``robots`` extra (Pinocchio, OSQP); they load on first use
# so that ``import ifrecon`` works without it.
_LAZY = {
    "Robot": "ifrecon.kinematics.robot",
    "load_robot": "ifrecon.kinematics.robot",
    "DifferentialIK": "ifrecon.kinematics.ik",
    "IKSettings": "ifrecon.kinematics.ik",
    "FeasibilityReport": "ifrecon.kinematics.feasibility",
    "Tolerances": "ifrecon.kinematics.feasibility",
    "check_feasibility": "ifrecon.kinematics.feasibility",
}


def __getattr__(name: str) -> object:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'ifrecon' has no attribute {name!r}")

__all__ = [  # noqa: RUF022 - grouped: core first, then the robot-aware names
    "DIMENSIONS",
    "JOYSTICK",
    "SIP_PUFF",
    "BadDemonstration",
    "BadInput",
    "Constraint",
    "Demonstration",
    "EnvironmentConstraint",
    "IfreconError",
    "Interface",
    "MergeOutcome",
    "Merger",
    "PaperMerger",
    "Reconstruction",
    "ReconstructionParams",
    "Segment",
    "TaskConstraint",
    "bspline",
    "butterworth",
    "compare",
    "demo_metrics",
    "load",
    "load_interface",
    "reconstruct",
    "save",
    "savitzky_golay",
    "segment_by_mode",
    "smooth",
    "DifferentialIK",
    "FeasibilityReport",
    "IKSettings",
    "Robot",
    "Tolerances",
    "check_feasibility",
    "load_robot",
]
