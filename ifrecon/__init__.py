"""ifrecon: interface-aware reconstruction of assistive-robot demonstrations.

Public API: :class:`Demonstration`, :func:`load`, :func:`save`, :func:`reconstruct`,
:class:`Reconstruction`, :class:`ReconstructionParams`, :class:`Interface`,
:func:`load_interface`, the constraints, the smoothing baselines and the metrics.
"""

from ifrecon.compare.baselines import bspline, butterworth, savitzky_golay, smooth
from ifrecon.compare.metrics import compare, demo_metrics
from ifrecon.core import batch as batch
from ifrecon.core.demonstration import Demonstration
from ifrecon.core.interface import DIMENSIONS, JOYSTICK, SIP_PUFF, Interface, load_interface
from ifrecon.core.params import ReconstructionParams
from ifrecon.exceptions import BadDemonstration, BadInput, IfreconError
from ifrecon.io import load, save
from ifrecon.lift.apply_constraints import MergeOutcome, Merger, PaperMerger
from ifrecon.lift.constraints import Constraint, EnvironmentConstraint, TaskConstraint
from ifrecon.lift.reconstruction import Reconstruction, reconstruct
from ifrecon.lift.segment import Segment, segment_by_mode
from ifrecon.version import __version__ as __version__

# The robot-aware parts need the ``robots`` extra (Pinocchio, OSQP); they load on first use
# so that ``import ifrecon`` works without it.
_LAZY = {
    "Robot": "ifrecon.robot.model",
    "load_robot": "ifrecon.robot.model",
    "DifferentialIK": "ifrecon.ik.differential_ik",
    "IKSettings": "ifrecon.ik.differential_ik",
    "FeasibilityReport": "ifrecon.feasibility.check",
    "Tolerances": "ifrecon.feasibility.check",
    "check_feasibility": "ifrecon.feasibility.check",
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
    "batch",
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
