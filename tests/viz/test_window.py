"""ifrecon.viz.window.RecordingWindow: records meshcat commands and replays them in a page."""

import base64
import json
import re

import pytest

pytest.importorskip("meshcat", reason="the viz extra (meshcat) is not installed")

import umsgpack  # a dependency of meshcat

from ifrecon.version import GENERATOR
from ifrecon.viz.window import RecordingWindow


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
    blobs = re.search(r"var commands = \[(.*?)\];", page).group(1)
    return [umsgpack.unpackb(base64.b64decode(b.strip('"'))) for b in blobs.split(",") if b]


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
    assert "var commands = [];" in RecordingWindow().html()


def test_the_page_embeds_the_viewer_and_fetches_nothing_from_the_network():
    page = RecordingWindow().html()
    assert "MeshCat.Viewer" in page and len(page) > 100_000  # main.min.js inline
    assert not re.search(r"""src=["']?http""", page)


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
