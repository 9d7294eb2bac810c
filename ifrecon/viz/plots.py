"""Small SVG plots over time for the page beside the 3-D view (no plotting library, no network).

Each plot carries a vertical cursor (an SVG line of class ``ifrecon-cursor``) that the page's
script moves with the animation's clock (:mod:`ifrecon.viz.window`), and a marker line at a
row worth seeing (the first failure, the nearest approach to a limit).
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

WIDTH, HEIGHT = 320, 110
"""Size of one plot [px]."""
LEFT, RIGHT, TOP, BOTTOM = 34, 6, 16, 16
"""Margins of the plotting area [px]."""
POINTS = 300
"""Samples per drawn series, at most (a 22 s demo at 100 Hz is 2200)."""
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
           "#7f7f7f", "#bcbd22", "#17becf")


@dataclass(frozen=True)
class Series:
    """One line of a plot.

    Attributes:
        name: Its label.
        values: One value per sample, in the plot's unit (non-finite values are left out).
        colour: CSS colour.
    """

    name: str
    values: F64
    colour: str


def _thin(t: F64, v: F64) -> tuple[F64, F64]:
    if len(t) <= POINTS:
        return t, v
    idx = np.unique(np.linspace(0, len(t) - 1, POINTS).round().astype(int))
    # each bin's smallest value (margins, σ ratios, clearances: the low ones matter), so a
    # short dip to a limit is not thinned away
    out: F64 = np.minimum.reduceat(v, idx)
    return t[idx], out


def svg_plot(title: str, time: F64, series: list[Series], *, unit: str = "",
             mark: float | None = None, mark_colour: str = "#e00000",
             floor: float | None = None, css_class: str = "") -> str:
    """One plot as an SVG element.

    Args:
        title: Heading inside the plot.
        time: Sample times [s] (N,), from the demonstration's start.
        series: The lines.
        unit: Unit of the y axis, for its labels.
        mark: A time [s] to mark with a vertical line (a failure, a nearest approach).
        mark_colour: That line's colour.
        floor: A y value drawn as a dashed line (a threshold).
        css_class: Extra class of the ``svg`` element.
    """
    t = np.asarray(time, dtype=float) - float(time[0])
    duration = float(t[-1]) if len(t) > 1 and t[-1] > 0 else 1.0
    finite = [s.values[np.isfinite(s.values)] for s in series]
    values = np.concatenate([f for f in finite if len(f)] or [np.zeros(1)])
    lo, hi = float(values.min()), float(values.max())
    if floor is not None and math.isfinite(floor):
        lo, hi = min(lo, floor), max(hi, floor)
    if hi - lo < 1e-12:
        lo, hi = lo - 0.5, hi + 0.5
    x0, x1 = LEFT, WIDTH - RIGHT
    y0, y1 = HEIGHT - BOTTOM, TOP

    def x(v: F64 | float) -> F64 | float:
        return x0 + (x1 - x0) * np.asarray(v) / duration

    def y(v: F64 | float) -> F64 | float:
        return y0 + (y1 - y0) * (np.asarray(v) - lo) / (hi - lo)

    parts = [f'<svg class="ifrecon-plot {css_class}" xmlns="http://www.w3.org/2000/svg" '
             f'width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}">',
             f'<rect x="{x0}" y="{y1}" width="{x1 - x0}" height="{y0 - y1}" fill="#fff" '
             'stroke="#bbb"/>',
             f'<text x="{x0}" y="11" font-size="11">{html.escape(title)}</text>',
             f'<text x="{x0 - 3}" y="{y1 + 8}" font-size="9" text-anchor="end">'
             f'{hi:.3g}</text>',
             f'<text x="{x0 - 3}" y="{y0}" font-size="9" text-anchor="end">{lo:.3g}</text>',
             f'<text x="{x1}" y="{HEIGHT - 3}" font-size="9" text-anchor="end">'
             f'{duration:.1f} s{(" · " + html.escape(unit)) if unit else ""}</text>']
    if floor is not None and math.isfinite(floor):
        parts.append(f'<line x1="{x0}" x2="{x1}" y1="{y(floor):.1f}" y2="{y(floor):.1f}" '
                     'stroke="#999" stroke-dasharray="3,3"/>')
    for s in series:
        keep = np.isfinite(s.values)
        if not keep.any():
            continue
        tt, vv = _thin(t[keep], s.values[keep])
        xs, ys = np.atleast_1d(x(tt)), np.atleast_1d(y(vv))
        pts = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(xs, ys))
        parts.append(f'<polyline fill="none" stroke="{s.colour}" stroke-width="1.5" '
                     f'points="{pts}"><title>{html.escape(s.name)}</title></polyline>')
    if mark is not None and math.isfinite(mark):
        mx = x(min(max(mark, 0.0), duration))
        parts.append(f'<line class="ifrecon-mark" x1="{mx:.1f}" x2="{mx:.1f}" y1="{y1}" '
                     f'y2="{y0}" stroke="{mark_colour}" stroke-width="2"/>')
    parts.append(f'<line class="ifrecon-cursor" x1="{x0}" x2="{x0}" y1="{y1}" y2="{y0}" '
                 f'stroke="#000" stroke-width="1" data-x0="{x0}" data-x1="{x1}" '
                 f'data-duration="{duration:.6g}"/>')
    parts.append("</svg>")
    return "".join(parts)
