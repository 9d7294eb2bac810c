"""A meshcat window that records every command, so a scene can be saved as a static page.

meshcat's own static export asks its server for the scene; recording the commands as they are
sent makes the export work with no server at all, and lets a live view forward them too.

The page is light: the commands are cut around their large binary payloads (mesh vertex and
face arrays), each distinct payload is stored once however many arms use it, and the whole
is gzip-compressed, as is meshcat's viewer script (850 kB, 230 kB compressed); the browser
inflates both with its own ``DecompressionStream``, so the page needs no network.
"""

from __future__ import annotations

import base64
import gzip
import html
import json
import os
from typing import Any

import umsgpack

from ifrecon.version import GENERATOR

SHARED_AT_LEAST = 4096
"""Binary payloads of at least this many bytes are stored once in a page and referred to."""

HTML = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><meta name="generator" content="{generator}"><title>{title}</title>
<style>body {{ margin: 0; font: 12px sans-serif; }}
#meshcat-pane {{ position: absolute; left: 0; top: 0; bottom: 0; right: {panel_width}px;
  overflow: hidden; }}
#ifrecon-panel {{ position: absolute; right: 0; top: 0; bottom: 0; width: {panel_width}px;
  overflow-y: auto; background: #fafafa; border-left: 1px solid #ccc; padding-top: 20px;
  box-sizing: border-box; }}
#ifrecon-panel h2 {{ font-size: 13px; margin: 8px 8px 4px; }}
#ifrecon-panel label, #ifrecon-panel p {{ display: block; margin: 2px 8px; }}
.swatch {{ display: inline-block; width: 10px; height: 10px; margin-right: 4px; }}
.ifrecon-verdict {{ color: #b00000; font-weight: bold; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="ifrecon-panel">{panel}</div>
<script id="ifrecon-viewer" type="application/octet-stream">{mainjs}</script>
<script id="ifrecon-scene" type="application/octet-stream">{scene}</script>
<script>
var layout = {layout};
async function inflate(id) {{
  const text = atob(document.getElementById(id).textContent.trim());
  const bytes = new Uint8Array(text.length);
  for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}}
function cursor(viewer) {{
  const lines = document.querySelectorAll(".ifrecon-cursor");
  const step = () => {{
    const t = viewer.animator ? viewer.animator.time : 0;
    for (const line of lines) {{
      const x0 = +line.dataset.x0, x1 = +line.dataset.x1, d = +line.dataset.duration;
      const x = x0 + (x1 - x0) * Math.max(0, Math.min(1, d > 0 ? t / d : 0));
      line.setAttribute("x1", x); line.setAttribute("x2", x);
    }}
    requestAnimationFrame(step);
  }};
  requestAnimationFrame(step);
}}
(async () => {{
  (0, eval)(new TextDecoder().decode(await inflate("ifrecon-viewer")));
  var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  window.viewer = viewer;
  const data = await inflate("ifrecon-scene");
  const chunk = (k) => data.subarray(layout.chunks[k][0],
                                     layout.chunks[k][0] + layout.chunks[k][1]);
  for (const parts of layout.commands) {{
    const size = parts.reduce((n, k) => n + layout.chunks[k][1], 0);
    const bytes = new Uint8Array(size);
    let at = 0;
    for (const k of parts) {{ bytes.set(chunk(k), at); at += layout.chunks[k][1]; }}
    viewer.handle_command_bytearray(bytes);
  }}
  for (const box of document.querySelectorAll("input[data-path]")) {{
    box.addEventListener("change", () => viewer.handle_command(
      {{type: "set_property", path: box.dataset.path, property: "visible", value: box.checked}}));
  }}
  cursor(viewer);
  document.title = {title_js} + " (ready)";
}})();
</script>
</body>
</html>
"""


def _payloads(value: Any, out: list[bytes]) -> None:
    """Collect the large binary payloads of a lowered command (depth first)."""
    if isinstance(value, umsgpack.Ext):
        value = value.data
    if isinstance(value, bytes | bytearray):
        if len(value) >= SHARED_AT_LEAST:
            out.append(bytes(value))
    elif isinstance(value, dict):
        for v in value.values():
            _payloads(v, out)
    elif isinstance(value, list | tuple):
        for v in value:
            _payloads(v, out)


class PageData:
    """The recorded commands cut into chunks, each distinct large payload stored once.

    Attributes:
        blob: The chunks, concatenated.
        chunks: ``(offset, length)`` of each chunk in ``blob``.
        commands: For each command, the chunks that make it up, in order.
    """

    def __init__(self) -> None:
        self._parts: list[bytes] = []
        self._size = 0
        self.chunks: list[tuple[int, int]] = []
        self.commands: list[list[int]] = []
        self._shared: dict[bytes, int] = {}

    def _chunk(self, data: bytes) -> int:
        self.chunks.append((self._size, len(data)))
        self._parts.append(data)
        self._size += len(data)
        return len(self.chunks) - 1

    def add(self, packed: bytes, payloads: list[bytes]) -> None:
        """Add one packed command whose large binary payloads are ``payloads``."""
        parts = []
        at = 0
        for p in payloads:
            k = packed.find(p, at)
            if k < 0:  # not laid out verbatim (never seen): keep the command whole
                continue
            if k > at:
                parts.append(self._chunk(packed[at:k]))
            if p not in self._shared:
                self._shared[p] = self._chunk(p)
            parts.append(self._shared[p])
            at = k + len(p)
        if at < len(packed) or not parts:
            parts.append(self._chunk(packed[at:]))
        self.commands.append(parts)

    @property
    def blob(self) -> bytes:
        """The chunks, concatenated."""
        return b"".join(self._parts)

    def command(self, k: int) -> bytes:
        """The ``k``-th command's packed bytes, as the page puts them together."""
        blob = self.blob
        return b"".join(blob[self.chunks[c][0]:self.chunks[c][0] + self.chunks[c][1]]
                        for c in self.commands[k])


class RecordingWindow:
    """Stands in for meshcat's ``ViewerWindow``.

    It keeps the packed commands and forwards them to a live window when one is given.
    """

    def __init__(self, live: Any = None) -> None:
        self.commands: list[bytes] = []
        self.page = PageData()
        self.live = live

    def send(self, command: Any) -> None:
        """Record (and forward) one meshcat command."""
        lowered = command.lower()
        packed = umsgpack.packb(lowered)
        self.commands.append(packed)
        payloads: list[bytes] = []
        _payloads(lowered, payloads)
        self.page.add(packed, payloads)
        if self.live is not None:
            self.live.send(command)

    def html(self, title: str = "ifrecon", panel: str = "", panel_width: int = 0) -> str:
        """A self-contained page that replays the commands (no network needed).

        Args:
            title: The page's title.
            panel: HTML shown beside the 3-D view (legend, toggles, plots); its checkboxes
                with a ``data-path`` show or hide that meshcat path, its SVG lines of class
                ``ifrecon-cursor`` follow the animation's time.
            panel_width: Width of the panel [px] (0: no panel).
        """
        import meshcat

        viewer = os.path.join(os.path.dirname(meshcat.__file__), "viewer", "dist", "main.min.js")
        with open(viewer, "rb") as f:
            mainjs = f.read()
        # mtime=0: the same scene gives the same page
        packed = base64.b64encode(gzip.compress(mainjs, 9, mtime=0)).decode()
        scene = base64.b64encode(gzip.compress(self.page.blob, 6, mtime=0)).decode()
        layout = json.dumps({"chunks": self.page.chunks, "commands": self.page.commands},
                            separators=(",", ":"))
        # The title names a user's file: escaped for HTML, and as a JSON string for the script.
        title_js = json.dumps(title).replace("<", "\\u003c")
        return HTML.format(title=html.escape(title), title_js=title_js, mainjs=packed,
                           scene=scene, layout=layout, generator=GENERATOR, panel=panel,
                           panel_width=int(panel_width))


def page_commands(page: str) -> list[bytes]:
    """The packed commands a page written by :meth:`RecordingWindow.html` replays, in order.

    Raises:
        ValueError: ``page`` is not such a page.
    """
    import re

    layout = re.search(r"^var layout = (\{.*\});$", page, re.M)
    scene = re.search(r'<script id="ifrecon-scene" type="application/octet-stream">([^<]*)<',
                      page)
    if layout is None or scene is None:
        raise ValueError("not a page ifrecon's viewer wrote")
    blob = gzip.decompress(base64.b64decode(scene.group(1)))
    spec = json.loads(layout.group(1))
    return [b"".join(blob[spec["chunks"][c][0]:spec["chunks"][c][0] + spec["chunks"][c][1]]
                     for c in parts) for parts in spec["commands"]]
