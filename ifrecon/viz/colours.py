"""The viewer's colours (RGB integers), shared by the 3-D scene and the page's panel."""

COLOURS = {"raw": 0x000000, "smoothed": 0x2ca02c, "reconstructed": 0xd62ad6,
           "task": 0x1f77b4, "environment": 0xff7f0e, "short": 0x888888,
           "interface-preserved": 0x9467bd, "infeasible": 0xe00000, "obstacle": 0x8c6d46,
           "arm": 0xd8d8d8, "ghost": 0x6a8cff, "nearest-limit": 0xe6a800,
           "least-singular": 0x9467bd, "failing-arm": 0xffb0b0}
DECISION_COLOURS = {"accepted": 0xd62ad6, "split": 0xe6a800, "rejected": 0x3050e0,
                    "kept": 0x00a0a0, "unchanged": 0x909090}
"""Colour of a final segment's path by the lift's decision (see
:data:`~ifrecon.viz.verdict.DECISIONS`)."""
COMPARE_COLOURS = (0x1f77b4, 0xff7f0e, 0x2ca02c, 0x8c564b, 0x17becf, 0xbcbd22)
"""Colours of further demonstrations compared in one view, in order."""

__all__ = ["COLOURS", "COMPARE_COLOURS", "DECISION_COLOURS"]
