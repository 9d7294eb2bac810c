"""meshcat visual inspection of demonstrations, reconstructions and feasibility reports.

Needs the ``viz`` extra (meshcat) and the ``robots`` extra. :func:`show` builds the scene;
:mod:`ifrecon.viz.server` runs meshcat's server robustly; :mod:`ifrecon.viz.window` records
the commands and writes a light self-contained page, whose panel :mod:`ifrecon.viz.panel`
builds; :mod:`ifrecon.viz.camera` frames the view, :mod:`ifrecon.viz.verdict` says what to
mark, :mod:`ifrecon.viz.meshes` lightens the robot's meshes.
"""

from ifrecon.viz.show import View, show

__all__ = ["View", "show"]
