"""The page's panel beside the 3-D view: the verdict, a legend with toggles, plots over time."""

from __future__ import annotations

import html
from collections.abc import Sequence
from typing import Any

import numpy as np

from ifrecon.viz.colours import COLOURS, DECISION_COLOURS
from ifrecon.viz.plots import PALETTE, Series, svg_plot

DECISION_NAMES = {"accepted": "merge accepted", "split": "merge split",
                  "rejected": "merge rejected (interface order kept)",
                  "kept": "kept for a constraint", "unchanged": "unchanged"}


def _swatch(colour: int | str) -> str:
    css = colour if isinstance(colour, str) else f"#{colour:06x}"
    return f'<span class="swatch" style="background:{css}"></span>'


def panel(report: Any, verdict: Any, demo: Any, demos: Sequence[tuple[str, str, int]],
          decisions: Sequence[str], boundaries: Sequence[tuple[int, tuple[str, ...]]],
          clearance: Any) -> str:
    """The panel's HTML.

    Args:
        report: The shown demonstration's feasibility report.
        verdict: Its :class:`~ifrecon.viz.verdict.Marks`.
        demo: The shown demonstration (its time [s]).
        demos: ``(key, label, colour)`` of each demonstration drawn; each gets a toggle of
            ``/meshcat/demos/KEY``.
        decisions: The lift's decision on each final segment (may be empty).
        boundaries: The boundaries marked, ``(sample, reasons)``.
        clearance: Clearance [m] per sample, or None.
    """
    time = np.asarray(demo.time, dtype=float)
    t0 = float(time[0])
    out = []
    if verdict.feasible:
        out.append(f'<h2>Verdict: feasible on {html.escape(str(report.robot))}</h2>')
        if verdict.row is not None:
            out.append(f"<p>{_swatch(COLOURS['nearest-limit'])}{html.escape(verdict.reason)}"
                       f" ({time[verdict.row] - t0:.2f} s)</p>")
        if verdict.singular_row is not None:
            out.append(f"<p>{_swatch(COLOURS['least-singular'])}least singular: "
                       f"σ_min/σ_max {verdict.singular:.3g} at row {verdict.singular_row} "
                       f"({time[verdict.singular_row] - t0:.2f} s)</p>")
    else:
        out.append(f'<h2 class="ifrecon-verdict">Verdict: {html.escape(report.verdict)} on '
                   f'{html.escape(str(report.robot))}</h2>')
        if verdict.row is not None:
            out.append(f"<p>{_swatch(COLOURS['infeasible'])}first failing row {verdict.row} "
                       f"({time[verdict.row] - t0:.2f} s); the ghost arm shows it"
                       + (f", {html.escape(', '.join(verdict.links))} in red"
                          if verdict.links else "") + "</p>")
        out.append(f'<p class="ifrecon-verdict">{html.escape(verdict.reason)}</p>')
    out.append("<h2>Shown</h2>")
    for key, label, colour in demos:
        out.append(f'<label><input type="checkbox" checked data-path="/meshcat/demos/{key}">'
                   f"{_swatch(colour)}{html.escape(label)}</label>")
    out.append('<label><input type="checkbox" checked data-path="/meshcat/robot">'
               f"{_swatch(COLOURS['arm'])}arm</label>")
    out.append('<label><input type="checkbox" checked data-path="/meshcat/obstacles">'
               f"{_swatch(COLOURS['obstacle'])}scene</label>")
    if decisions:
        out.append("<h2>The lift's decisions (path colour)</h2>")
        for d in dict.fromkeys(decisions):
            n = sum(1 for x in decisions if x == d)
            out.append(f"<p>{_swatch(DECISION_COLOURS[d])}{DECISION_NAMES[d]}: {n} "
                       f"segment{'s' if n != 1 else ''}</p>")
    if boundaries:
        kinds = [next((r.split(":")[0] for r in reasons), "short") for _, reasons in boundaries]
        out.append("<h2>Boundaries (spheres)</h2>")
        for kind in dict.fromkeys(kinds):
            out.append(f"<p>{_swatch(COLOURS.get(kind, COLOURS['short']))}{html.escape(kind)}: "
                       f"{kinds.count(kind)}</p>")
    out.append("<h2>Over time</h2>")
    mark = None if verdict.row is None else float(time[verdict.row] - t0)
    mark_colour = "#e00000" if not verdict.feasible else f"#{COLOURS['nearest-limit']:06x}"
    margin = np.degrees(np.asarray(report.margin, dtype=float))
    series = [Series(name, margin[:, j], PALETTE[j % len(PALETTE)])
              for j, name in enumerate(report.joint_names) if np.isfinite(margin[:, j]).any()]
    out.append(svg_plot("joint margins to their limits", time, series, unit="deg",
                        mark=mark, mark_colour=mark_colour, floor=0.0, css_class="margins"))
    singular = np.asarray(report.singularity, dtype=float)
    out.append(svg_plot("singularity σ_min/σ_max", time,
                        [Series("σ_min/σ_max", singular, "#9467bd")],
                        mark=None if verdict.singular_row is None else
                        float(time[verdict.singular_row] - t0), mark_colour="#9467bd",
                        floor=float(report.tolerances.singular)
                        if hasattr(report.tolerances, "singular") else None,
                        css_class="singularity"))
    if clearance is not None and np.isfinite(np.asarray(clearance, dtype=float)).any():
        c = np.asarray(clearance, dtype=float)
        out.append(svg_plot("clearance to the scene", time, [Series("clearance", c, "#8c6d46")],
                            unit="m", mark=mark, mark_colour=mark_colour, floor=0.0,
                            css_class="clearance"))
    else:
        out.append("<p>clearance: no scene</p>")
    return "".join(out)
