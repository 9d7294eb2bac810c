"""ifrecon/io/exports.py: the registry of dataset exports, and ``ifrecon export`` over it."""

import json
import re

import numpy as np
import pytest

from ifrecon.cli import command_parsers, main
from ifrecon.core.dataset import Episode, build
from ifrecon.exceptions import MissingDependency, OutputRefused
from ifrecon.io.exports import EXPORTERS
from ifrecon.io.ownership import written_by_ifrecon
from tests.conftest import simple_demo

NAMES = [f"joint{k}" for k in range(1, 8)]


def test_export_cli(tmp_path, demo_folder, capsys):
    pytest.importorskip("h5py")
    out = tmp_path / "x.hdf5"
    assert main(["export", str(demo_folder), "--format", "robomimic", "-o", str(out)]) == 0
    assert "3 episodes" in capsys.readouterr().out and out.is_file()


@pytest.fixture(scope="module")
def small():
    # with joint angles, so that every exporter (the joint trajectories too) has its input
    return build([Episode(simple_demo(n).with_(joints=np.zeros((n, 7))), None, None)
                  for n in (20, 30)], "raw")


def _output(tmp_path, name):
    e = EXPORTERS[name]
    return tmp_path / ("out" if e.folder else f"out{e.kind}")


def _write(name, ds, out, **kwargs):
    try:
        return EXPORTERS[name].write(ds, out, **{"overwrite": False, "inputs": [],
                                                 "joint_names": NAMES, **kwargs})
    except MissingDependency as err:
        pytest.skip(f"the learn extra is not installed ({err})")


def test_export_format_choices_are_the_registry_keys():
    fmt = next(a for a in command_parsers()["export"]._actions if a.dest == "format")
    assert tuple(fmt.choices) == tuple(EXPORTERS)


def test_the_export_help_describes_every_format():
    text = " ".join(command_parsers()["export"].format_help().split())
    for name, e in EXPORTERS.items():
        assert f"{name}: {e.description}" in text


def test_only_file_exporters_name_the_kind_of_their_file():
    for name, e in EXPORTERS.items():
        assert (e.kind is None) == e.folder, name
        assert e.kind is None or re.fullmatch(r"\.[a-z0-9]+", e.kind), name


@pytest.mark.parametrize("name", list(EXPORTERS))
def test_an_exporter_writes_a_folder_exactly_when_its_entry_says_so(small, tmp_path, name):
    out = _write(name, small, _output(tmp_path, name))
    assert out == _output(tmp_path, name)
    assert out.is_dir() == EXPORTERS[name].folder and out.exists()


@pytest.mark.parametrize("name", list(EXPORTERS))
def test_an_exporters_output_is_ifrecon_s_of_the_kind_its_entry_names(small, tmp_path, name):
    out = _write(name, small, _output(tmp_path, name))
    assert written_by_ifrecon(out, EXPORTERS[name].kind)


@pytest.mark.parametrize("name", list(EXPORTERS))
def test_an_exporter_passes_the_inputs_on_and_never_writes_onto_one(small, tmp_path, name):
    out = _output(tmp_path, name)
    given = out if not EXPORTERS[name].folder else out / "in.csv"
    given.parent.mkdir(parents=True, exist_ok=True)
    given.write_text("the user's input")
    with pytest.raises(OutputRefused, match="the input"):
        _write(name, small, out, overwrite=True, inputs=[given])
    assert given.read_text() == "the user's input"


def test_the_lerobot_entry_passes_the_robot_type_on(small, tmp_path):
    out = _write("lerobot", small, tmp_path / "lr", robot_type="jaco2")
    assert json.loads((out / "meta" / "info.json").read_text())["robot_type"] == "jaco2"


def _turning(n=600):
    """A demonstration whose tool turns two and a half times about a tilted axis."""
    axis = np.array([0.3, -0.2, 0.93]) / np.linalg.norm([0.3, -0.2, 0.93])
    theta = np.linspace(0.0, 5 * np.pi, n)
    from ifrecon.core import quaternion as quat

    return simple_demo(n, orientation=quat.exp(theta[:, None] * axis)), theta[:, None] * axis


def test_exported_rotation_vectors_are_free_of_2pi_jumps_and_say_their_convention(tmp_path):
    # issue 17: past a full turn too, the state's rotation vector keeps turning (no 2π jump
    # back), in the LeRobot and the robomimic export, and each states its convention
    from ifrecon.core.dataset import ROTATION

    demo, expected = _turning()
    ds = build([Episode(demo, None, None)], "raw")
    out = _write("lerobot", ds, tmp_path / "lr")
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["ifrecon"]["rotation"] == ROTATION
    pq = pytest.importorskip("pyarrow.parquet")
    state = np.array(pq.read_table(out / "data" / "chunk-000" / "file-000.parquet").to_pydict()[
        "observation.state"])
    np.testing.assert_allclose(state[:, 3:6], expected, atol=1e-5)  # float32
    assert np.abs(np.diff(state[:, 3:6], axis=0)).max() < 0.05
    h5py = pytest.importorskip("h5py")
    out = _write("robomimic", ds, tmp_path / "rm.hdf5")
    with h5py.File(out, "r") as f:
        env = json.loads(f["data"].attrs["env_args"])
        rv = np.asarray(f["data"]["demo_0"]["obs"]["eef_rotvec"])
    assert env["env_kwargs"]["rotation"] == ROTATION
    np.testing.assert_allclose(rv, expected, atol=1e-9)
