"""A wheel install (not only editable) carries everything the package reads at run time."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    r = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(out), str(ROOT)], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    return next(out.glob("ifrecon-*.whl"))


def test_wheel_holds_the_example_data(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert "ifrecon/data/pick_and_place_sip_puff.csv" in names
    assert "ifrecon/py.typed" in names
    assert "ifrecon/robot_data/xarm7.toml" in names
    assert "ifrecon/robot_data/jaco2.toml" in names
    assert "ifrecon/urdf_data/j2s7s300.urdf" in names


def test_wheel_holds_every_subpackage(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    source = ROOT / "ifrecon"
    missing = [str(f.relative_to(ROOT)) for f in source.rglob("*.py")
               if str(f.relative_to(ROOT)) not in names]
    assert not missing, f"modules absent from the wheel: {missing}"


def test_robots_load_from_the_installed_wheel(wheel, tmp_path):
    pytest.importorskip("pinocchio")
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target",
                    str(target), str(wheel)], check=True)
    code = ("import sys; sys.path.insert(0, sys.argv[1]); "
            "from ifrecon.robot.model import load_robot, config_dir; "
            "assert str(config_dir()).startswith(sys.argv[1]), config_dir(); "
            "print(load_robot('jaco2').nq, load_robot('xarm7').nv)")
    r = subprocess.run([sys.executable, "-I", "-c", code, str(target)], cwd=tmp_path,
                       capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["11", "7"]


def test_demo_runs_from_the_installed_wheel(wheel, tmp_path):
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target",
                    str(target), str(wheel)], check=True)
    code = "import ifrecon, sys; from ifrecon.cli import main; " \
           "assert ifrecon.__file__.startswith(sys.argv[1]); " \
           "from ifrecon.examples import example_paths; " \
           "sys.exit(main(['metrics', *map(str, example_paths())]))"
    r = subprocess.run([sys.executable, "-I", "-c", f"import sys; sys.path.insert(0, "
                        f"{str(target)!r}); " + code, str(target)],
                       cwd=tmp_path, capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    assert "Table 1" in r.stdout
