"""meshcat visual inspection of demonstrations, reconstructions and feasibility reports.

Needs the ``viz`` extra (meshcat) and the ``robots`` extra. :func:`show` builds the scene;
:mod:`ifrecon.viz.server` runs meshcat's server robustly; :mod:`ifrecon.viz.html` writes
a self-contained page.
"""

from ifrecon.viz.show import View, show

__all__ = ["View", "show"]
