"""ifrecon.viz.window.RecordingWindow: records meshcat commands and replays them in a page."""

import base64
import json
import re

import pytest

pytest.importorskip("meshcat", reason="the viz extra (meshcat) is not installed")

import umsgpack  # a dependency of meshcat

from ifrecon.version import GENERATOR
from ifrecon.viz.window import SHARED_AT_LEAST, RecordingWindow, page_commands


class Command:
    """What meshcat sends: an object whose lower() is the message."""

    def __init__(self, path):
        self.path = path

    def lower(self):
        return {"type": "set_transform", "path": self.path, "matrix": [1.0, 0.0]}


class Live:
    def __init__(self):
        self.sent = []

    def send(self, command):
        self.sent.append(command)


def _commands_of(page):
    return [umsgpack.unpackb(c) for c in page_commands(page)]


def test_send_records_each_command_packed_in_order():
    window = RecordingWindow()
    window.send(Command("/meshcat/a"))
    window.send(Command("/meshcat/b"))
    assert [umsgpack.unpackb(c)["path"] for c in window.commands] == ["/meshcat/a",
                                                                      "/meshcat/b"]


def test_send_forwards_the_command_itself_to_a_live_window():
    live = Live()
    window = RecordingWindow(live)
    command = Command("/meshcat/a")
    window.send(command)
    assert live.sent == [command] and len(window.commands) == 1


def test_the_page_replays_the_recorded_commands_in_order():
    window = RecordingWindow()
    for path in ("/meshcat/a", "/meshcat/b", "/meshcat/c"):
        window.send(Command(path))
    assert [c["path"] for c in _commands_of(window.html())] == ["/meshcat/a", "/meshcat/b",
                                                                "/meshcat/c"]


def test_an_empty_window_gives_a_page_with_no_commands():
    assert page_commands(RecordingWindow().html()) == []


def test_the_page_embeds_the_viewer_compressed_and_fetches_nothing_from_the_network():
    import gzip
    import os

    import meshcat

    page = RecordingWindow().html()
    packed = re.search(r'<script id="ifrecon-viewer" type="application/octet-stream">([^<]*)<',
                       page).group(1)
    viewer = os.path.join(os.path.dirname(meshcat.__file__), "viewer", "dist", "main.min.js")
    with open(viewer, "rb") as f:
        assert gzip.decompress(base64.b64decode(packed)) == f.read()
    assert len(page) < 400_000  # 850 kB of script, compressed
    assert not re.search(r"""src=["']?http""", page)


class Mesh:
    """A command with a large binary payload, as meshcat packs a mesh's arrays."""

    def __init__(self, path, data):
        self.path, self.data = path, data

    def lower(self):
        return {"type": "set_object", "path": self.path,
                "object": {"geometries": [{"array": umsgpack.Ext(0x17, self.data)}]}}


def test_a_payload_two_commands_share_is_stored_once_and_replayed_in_both():
    data = bytes(range(256)) * (SHARED_AT_LEAST // 256 + 4)
    window = RecordingWindow()
    window.send(Mesh("/meshcat/robot/a", data))
    window.send(Mesh("/meshcat/ghost/a", data))
    assert window.page.blob.count(data) == 1
    replayed = _commands_of(window.html())
    assert [c["path"] for c in replayed] == ["/meshcat/robot/a", "/meshcat/ghost/a"]
    assert all(c["object"]["geometries"][0]["array"].data == data for c in replayed)


def test_the_page_names_ifrecon_as_its_generator():
    page = RecordingWindow().html()
    assert f'<meta name="generator" content="{GENERATOR}">' in page


def test_a_hostile_title_is_escaped_for_html_and_for_the_script():
    title = "</script><script>alert(1)</script> & co"
    page = RecordingWindow().html(title)
    assert "<title>&lt;/script&gt;&lt;script&gt;alert(1)&lt;/script&gt; &amp; co</title>" in page
    assert "alert(1)</script>" not in page
    js = re.search(r"document\.title = (.*) \+ \" \(ready\)\";", page).group(1)
    assert json.loads(js) == title
