"""A meshcat window that records every command, so a scene can be saved as a static page.

meshcat's own static export asks its server for the scene; recording the commands as they are
sent makes the export work with no server at all, and lets a live view forward them too.
"""

from __future__ import annotations

import base64
import html
import json
import os
from typing import Any

import umsgpack

from ifrecon.version import GENERATOR

HTML = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><meta name="generator" content="{generator}"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<script>{mainjs}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var commands = [{commands}];
(async () => {{
  for (const c of commands) {{
    const buffer = await (await fetch("data:application/octet-binary;base64," + c)).arrayBuffer();
    viewer.handle_command_bytearray(new Uint8Array(buffer));
  }}
  document.title = {title_js} + " (ready)";
}})();
</script>
</body>
</html>
"""


class RecordingWindow:
    """Stands in for meshcat's ``ViewerWindow``.

    It keeps the packed commands and forwards them to a live window when one is given.
    """

    def __init__(self, live: Any = None) -> None:
        self.commands: list[bytes] = []
        self.live = live

    def send(self, command: Any) -> None:
        """Record (and forward) one meshcat command."""
        self.commands.append(umsgpack.packb(command.lower()))
        if self.live is not None:
            self.live.send(command)

    def html(self, title: str = "ifrecon") -> str:
        """A self-contained page that replays the commands (no network needed)."""
        import meshcat

        viewer = os.path.join(os.path.dirname(meshcat.__file__), "viewer", "dist", "main.min.js")
        with open(viewer, encoding="utf-8") as f:
            mainjs = f.read()
        cmds = ",".join(f'"{base64.b64encode(c).decode()}"' for c in self.commands)
        # The title names a user's file: escaped for HTML, and as a JSON string for the script.
        title_js = json.dumps(title).replace("<", "\\u003c")
        return HTML.format(title=html.escape(title), title_js=title_js, mainjs=mainjs,
                           commands=cmds, generator=GENERATOR)
