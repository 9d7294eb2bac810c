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

__version__ = "0.1.0"

__all__ = [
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
]
