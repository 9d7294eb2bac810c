"""The README's examples run as written: its Python blocks in order, its scene file as given."""

import re
import shutil
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
TEXT = README.read_text(encoding="utf-8")
PYTHON = re.findall(r"```python\n(.*?)```", TEXT, flags=re.S)
TOML = re.findall(r"```toml\n(.*?)```", TEXT, flags=re.S)

# a tetrahedron, the smallest closed mesh, for the scene example's bowl.stl
STL = """solid bowl
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0.05 0 0
  vertex 0 0.05 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 0 0 0.05
  vertex 0.05 0 0
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 0.05 0
  vertex 0 0 0.05
 endloop
endfacet
facet normal 1 1 1
 outer loop
  vertex 0.05 0 0
  vertex 0 0 0.05
  vertex 0 0.05 0
 endloop
endfacet
endsolid bowl
"""


@pytest.fixture
def workspace(tmp_path, monkeypatch):
    """The files the README's examples name: demo.csv, poses.csv, demos/, scene.toml."""
    pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")
    from ifrecon.examples import example_paths

    sip_puff = next(p for p in example_paths() if "sip_puff" in p.name)
    shutil.copy(sip_puff, tmp_path / "demo.csv")
    (tmp_path / "demos").mkdir()
    for p in example_paths():
        shutil.copy(p, tmp_path / "demos" / p.name)
    header, *rows = [line for line in sip_puff.read_text().splitlines()
                     if not line.startswith("#")]
    names = header.split(",")
    keep = [names.index(c) for c in ("time", "x", "y", "z", "qx", "qy", "qz", "qw")]
    (tmp_path / "poses.csv").write_text("\n".join(
        ",".join(r.split(",")[k] for k in keep) for r in [header, *rows]) + "\n")
    scene = next(t for t in TOML if "[[obstacle]]" in t)
    (tmp_path / "scene.toml").write_text(scene)
    (tmp_path / "bowl.stl").write_text(STL)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_readme_has_the_examples_this_test_runs():
    assert len(PYTHON) >= 4 and any("[[obstacle]]" in t for t in TOML)


@pytest.mark.slow
def test_the_python_examples_run_as_written(workspace):
    namespace: dict[str, object] = {}
    for k, block in enumerate(PYTHON):
        code = compile(block, f"README.md python block {k + 1}", "exec")
        exec(code, namespace)
    assert (workspace / "lifted.csv").is_file()
    assert (workspace / "out" / "lerobot" / "meta" / "info.json").is_file()
    assert (workspace / "out" / "demos.hdf5").is_file()
