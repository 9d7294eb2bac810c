"""Issue 12: every bad argument raises BadInput naming the argument, what was found and wanted."""

import copy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ifrecon import reconstruct
from ifrecon.compare.baselines import bspline, butterworth, savitzky_golay, smooth
from ifrecon.compare.metrics import active_dimensions, compare, demo_metrics
from ifrecon.core.params import ReconstructionParams
from ifrecon.exceptions import BadDemonstration, BadInput, BadParameter, BadRobotConfig
from ifrecon.lift.constraints import EnvironmentConstraint, TaskConstraint
from tests.conftest import simple_demo

NAN, INF = float("nan"), float("inf")


# ------------------------------------------------------------------ 1. ReconstructionParams
@pytest.mark.parametrize("value", [NAN, INF, -INF, "3", None, 2.5, 0])
def test_params_refuse_an_epsilon_that_is_not_a_whole_number_of_samples(value):
    with pytest.raises(BadParameter, match=r"parameter epsilon=.*an integer number of samples"):
        ReconstructionParams(epsilon=value)


@pytest.mark.parametrize("value", [-0.01, NAN, INF])
def test_params_refuse_a_negative_or_non_finite_delta(value):
    with pytest.raises(BadParameter, match=r"parameter delta=.*expected a finite value ≥ 0 \[m\]"):
        ReconstructionParams(delta=value)


def test_params_accept_a_zero_delta():
    assert ReconstructionParams(delta=0.0).delta == 0.0


@pytest.mark.parametrize("name", ["epsilon_s", "delta", "gripper_tolerance", "still_position",
                                  "still_rotation", "active_linear", "active_angular"])
def test_params_refuse_a_non_numeric_field(name):
    with pytest.raises(BadParameter, match=rf"parameter {name}='x': expected"):
        ReconstructionParams(**{name: "x"})


def test_params_print_numpy_values_as_plain_numbers():
    with pytest.raises(BadParameter, match=r"parameter delta=-1\.5: ") as err:
        ReconstructionParams(delta=np.float64(-1.5))
    assert "np.float64" not in str(err.value)


# ------------------------------------------------------------------ 2. epsilon or epsilon_s
def test_updated_refuses_epsilon_and_epsilon_s_together():
    with pytest.raises(BadParameter, match=r"either epsilon \[samples\] or epsilon_s \[s\], "
                                           r"not both \(epsilon=50 was given too\)"):
        ReconstructionParams().updated(epsilon=50, epsilon_s=0.5)


def test_reconstruct_refuses_epsilon_and_epsilon_s_overrides_together():
    with pytest.raises(BadParameter, match="not both"):
        reconstruct(simple_demo(), epsilon=50, epsilon_s=0.5)


def test_updated_ignores_none_as_the_cli_passes_for_options_not_given():
    params = ReconstructionParams().updated(epsilon=None, epsilon_s=0.5, delta=None)
    assert (params.epsilon_s, params.delta) == (0.5, 0.02)


def test_updated_epsilon_replaces_an_earlier_epsilon_s():
    params = ReconstructionParams(epsilon_s=0.5).updated(epsilon=50)
    assert (params.epsilon, params.epsilon_s) == (50, None)


# ------------------------------------------------------------------ 3. reconstruct arguments
def test_reconstruct_refuses_none():
    with pytest.raises(BadParameter, match=r"parameter demo=None: expected a Demonstration"):
        reconstruct(None)  # type: ignore[arg-type]


@pytest.mark.parametrize("path", ["demo.csv", Path("demo.csv")])
def test_reconstruct_of_a_path_says_to_load_it_first(path):
    with pytest.raises(BadParameter, match=r"demo='demo.csv'.*load the file first with "
                                           r"ifrecon\.load\(path\)"):
        reconstruct(path)  # type: ignore[arg-type]


def test_reconstruct_refuses_a_constraint_without_name_and_violated():
    with pytest.raises(BadParameter, match=r"constraints\[0\]=5: expected a constraint: .*"
                                           r"`name` \(str\) and a `violated\(segment\)`"):
        reconstruct(simple_demo(), constraints=[5])  # type: ignore[list-item]


def test_reconstruct_refuses_constraints_that_are_not_a_sequence():
    with pytest.raises(BadParameter, match=r"parameter constraints=5: expected a sequence"):
        reconstruct(simple_demo(), constraints=5)  # type: ignore[arg-type]


def test_reconstruct_refuses_a_merger_that_is_not_callable():
    with pytest.raises(BadParameter, match=r"parameter merger=5: expected a callable merger"):
        reconstruct(simple_demo(), merger=5)  # type: ignore[arg-type]


def test_reconstruct_refuses_an_unknown_override():
    with pytest.raises(BadParameter, match=r"parameter epsilonn=5: expected a field of "
                                           r"ReconstructionParams: one of .*epsilon,"):
        reconstruct(simple_demo(), epsilonn=5)


def test_reconstruct_refuses_params_of_the_wrong_type():
    with pytest.raises(BadParameter, match=r"parameter params=\{'epsilon': 5\}: expected a "
                                           r"ReconstructionParams"):
        reconstruct(simple_demo(), params={"epsilon": 5})  # type: ignore[arg-type]


def test_environment_constraint_refuses_a_negative_delta():
    with pytest.raises(BadParameter, match=r"parameter delta=-0\.1: expected a finite clearance"):
        EnvironmentConstraint(-0.1)


def test_task_constraint_refuses_a_nan_tolerance():
    with pytest.raises(BadParameter, match=r"parameter tolerance=nan: expected"):
        TaskConstraint(NAN)


# ------------------------------------------------------------------ 4. Demonstration fields
@pytest.mark.parametrize(("joints", "found"), [
    ({}, "non-numeric dict"),
    (np.zeros(5), r"shape \(5,\)"),
    (np.zeros((5, 2, 2)), r"shape \(5, 2, 2\)"),
    (np.zeros((5, 0)), r"shape \(5, 0\)"),
    (3.0, r"shape \(\)"),
    (np.zeros((4, 7)), "4 rows; expected 5 rows"),
    ([["a"] * 7] * 5, "non-numeric list"),
])
def test_demonstration_refuses_bad_joints_naming_the_field(joints, found):
    with pytest.raises(BadDemonstration, match=rf"field 'joints': found {found}") as err:
        simple_demo(joints=joints)
    assert err.value.field == "joints"


def test_demonstration_refuses_non_finite_joints_at_their_row():
    joints = np.zeros((5, 7))
    joints[3, 2] = NAN
    with pytest.raises(BadDemonstration, match=r"field 'joints' row 3: .*finite joint angles"):
        simple_demo(joints=joints)


@pytest.mark.parametrize("interface", [5, None, [1, 2]])
def test_demonstration_refuses_an_interface_of_the_wrong_type(interface):
    with pytest.raises(BadDemonstration, match=r"field 'interface': found .*expected an "
                                               r"Interface, a built-in interface name"):
        simple_demo(interface=interface)


def test_demonstration_refuses_a_robot_name_that_is_not_a_string():
    with pytest.raises(BadDemonstration, match=r"field 'robot': found int 7; expected a str"):
        simple_demo(robot=7)


def test_demonstration_refuses_non_numeric_clearance():
    with pytest.raises(BadDemonstration, match=r"field 'clearance': found non-numeric"):
        simple_demo(clearance=["a"] * 5)


def test_time_message_prints_plain_numbers():
    with pytest.raises(BadDemonstration, match=r"row 2: found 0\.5 after 1\.0; expected "
                                               r"strictly increasing"):
        simple_demo(time=[0.0, 1.0, 0.5, 2.0, 3.0])


def test_gripper_message_prints_a_plain_number():
    with pytest.raises(BadDemonstration, match=r"field 'gripper' row 2: found 1\.2; expected"):
        simple_demo(gripper=[0, 0, 1.2, 0, 0])


def test_mode_message_prints_a_plain_number():
    with pytest.raises(BadDemonstration, match=r"field 'mode' row 2: found 1\.5; expected"):
        simple_demo(mode=[1, 1, 1.5, 1, 1])


# ------------------------------------------------------------------ 5. joint vectors
@pytest.mark.parametrize(("angles", "found"), [
    ([0.0] * 6, "found 6 values"),
    ([0.0] * 8, "found 8 values"),
    ([0.0, 0.0, NAN, 0.0, 0.0, 0.0, 0.0], r"found \[0\.0, 0\.0, nan, .*which is not finite"),
    ([0.0, INF, 0.0, 0.0, 0.0, 0.0, 0.0], r"found \[0\.0, inf, .*which is not finite"),
    (["a"] * 7, "found non-numeric"),
    (np.zeros((2, 7)), r"found shape \(2, 7\)"),
    (0.5, "found the single number 0.5"),
])
def test_fk_refuses_a_bad_joint_vector_naming_the_length_expected(xarm, angles, found):
    with pytest.raises(BadInput, match=rf"robot 'xarm7': fk\(angles\): {found}.*expected 7 "
                                       r"finite joint angles \[rad\] \(nv=7, one per joint: "
                                       r"joint1, "):
        xarm.fk(angles)


def test_fk_accepts_nv_angles_on_a_robot_with_continuous_joints(jaco):
    assert jaco.nq > jaco.nv
    p, q = jaco.fk(np.zeros(jaco.nv))
    assert p.shape == (3,) and q.shape == (4,)


def test_fk_refuses_nq_numbers_on_a_robot_with_continuous_joints(jaco):
    with pytest.raises(BadInput, match=rf"found {jaco.nq} values; expected {jaco.nv} finite"):
        jaco.fk(np.zeros(jaco.nq))


@pytest.mark.parametrize("method", ["jacobian", "placement", "q_of"])
def test_other_joint_methods_refuse_a_wrong_length(xarm, method):
    with pytest.raises(BadInput, match=rf"{method}\(angles\): found 3 values; expected 7"):
        getattr(xarm, method)([0.0, 0.0, 0.0])


def test_margins_refuse_a_path_with_nan(xarm):
    path = np.zeros((3, 7))
    path[1, 0] = NAN
    with pytest.raises(BadInput, match=r"margins\(angles\): .*not finite.*or a path of them of "
                                       r"shape \(N, 7\)"):
        xarm.margins(path)


def test_angles_of_refuses_a_configuration_of_the_wrong_length(jaco):
    with pytest.raises(BadInput, match=rf"angles_of\(q\): found {jaco.nv} values; expected a "
                                       rf"Pinocchio configuration of nq={jaco.nq}"):
        jaco.angles_of(np.zeros(jaco.nv))


# ------------------------------------------------------------------ 6. compare, merger, sim
def test_compare_refuses_datasets_without_raw(pick_place):
    m = demo_metrics(pick_place)
    with pytest.raises(BadParameter, match=r"datasets=\['smoothed'\]: expected dataset names "
                                           r"that include 'raw'"):
        compare({"smoothed": [m]})


def test_compare_refuses_datasets_of_different_lengths(pick_place):
    m = demo_metrics(pick_place)
    with pytest.raises(BadParameter, match=r"datasets=\{'raw': 1, 'smoothed': 2\}: expected "
                                           r"the same, non-zero number"):
        compare({"raw": [m], "smoothed": [m, m]})


def test_compare_refuses_items_that_are_not_demo_metrics():
    with pytest.raises(BadParameter, match=r"datasets\['raw'\]\[0\]=5: expected DemoMetrics"):
        compare({"raw": [5]})  # type: ignore[list-item]


def test_kinematic_merger_refuses_a_negative_delta(xarm):
    from ifrecon.lift.kinematic_merger import KinematicMerger

    with pytest.raises(BadParameter, match=r"parameter delta=-0\.01: expected a finite"):
        KinematicMerger(xarm, delta=-0.01)


def test_kinematic_merger_without_joints_names_the_merger(xarm, pick_place):
    from ifrecon.lift.kinematic_merger import KinematicMerger

    with pytest.raises(BadParameter, match=r"merger=KinematicMerger\(robot='xarm7'\): "
                                           r"expected a KinematicMerger used with "
                                           r"reconstruct\(demo, robot=\.\.\.\)"):
        reconstruct(pick_place, merger=KinematicMerger(xarm))


def test_point_clearance_refuses_a_mesh_obstacle():
    pytest.importorskip("pinocchio")
    from ifrecon.robot.scene import Obstacle
    from ifrecon.sim.geometry import point_clearance

    mesh = Obstacle("shelf", "mesh", (1.0, 1.0, 1.0), file="shelf.stl")
    with pytest.raises(BadInput, match=r"obstacle 'shelf': point_clearance handles box, "
                                       r"sphere and cylinder obstacles; found a mesh"):
        point_clearance([mesh], np.zeros((2, 3)))


def test_point_clearance_refuses_points_of_the_wrong_shape():
    pytest.importorskip("pinocchio")
    from ifrecon.robot.scene import Obstacle
    from ifrecon.sim.geometry import point_clearance

    ball = Obstacle("ball", "sphere", (0.1,))
    with pytest.raises(BadParameter, match=r"parameter points=\[0\.0, 0\.0\]: expected an "
                                           r"\(N, 3\) array"):
        point_clearance([ball], np.zeros(2))


def test_task_frame_refuses_a_home_tool_straight_above_the_base():
    pytest.importorskip("pinocchio")
    from ifrecon.sim.geometry import TaskFrame

    class Upright:
        name = "upright"
        home = np.zeros(1)

        def fk(self, angles):
            return np.array([0.0, 0.0, 0.8]), np.array([0.0, 0.0, 0.0, 1.0])

    with pytest.raises(BadInput, match=r"robot 'upright': home tool position \[0\.0, 0\.0, "
                                       r"0\.8\] m is straight above the base"):
        TaskFrame(Upright())  # type: ignore[arg-type]


# ------------------------------------------------------------------ 7. scene files
TETRAHEDRON = """solid t
facet normal 0 0 -1
outer loop
vertex 0 0 0
vertex 0 0.1 0
vertex 0.1 0 0
endloop
endfacet
facet normal 0 -1 0
outer loop
vertex 0 0 0
vertex 0.1 0 0
vertex 0 0 0.1
endloop
endfacet
facet normal -1 0 0
outer loop
vertex 0 0 0
vertex 0 0 0.1
vertex 0 0.1 0
endloop
endfacet
facet normal 1 1 1
outer loop
vertex 0.1 0 0
vertex 0 0.1 0
vertex 0 0 0.1
endloop
endfacet
endsolid t
"""


def _scene(tmp_path: Path, text: str, name: str = "scene.toml") -> Path:
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def _load(path: Path):
    pytest.importorskip("pinocchio")
    from ifrecon.robot.scene import load_scene

    return load_scene(path)


def test_scene_refuses_an_unknown_top_level_key(tmp_path):
    path = _scene(tmp_path, 'obstacles_ = 1\n[[obstacle]]\ntype = "sphere"\nradius = 0.1\n')
    with pytest.raises(BadInput, match=rf"{path}: unknown key 'obstacles_'; a scene holds only"):
        _load(path)


def test_scene_refuses_an_unknown_obstacle_key_listing_the_allowed_ones(tmp_path):
    path = _scene(tmp_path, '[[obstacle]]\nname = "table"\ntype = "box"\nsize = [1, 1, 0.1]\n'
                            'radius = 0.2\n')
    with pytest.raises(BadInput, match=rf"{path}: obstacle 'table': unknown key 'radius' for a "
                                       r"box; allowed keys: name, type, xyz, rpy, size"):
        _load(path)


@pytest.mark.parametrize(("body", "key"), [
    ('type = "sphere"\nradius = -0.1', "radius"),
    ('type = "cylinder"\nradius = 0.1\nlength = 0.0', "length"),
    ('type = "box"\nsize = [1, inf, 1]', "size"),
    ('type = "sphere"\nradius = nan', "radius"),
])
def test_scene_refuses_a_size_that_is_not_positive_and_finite(tmp_path, body, key):
    path = _scene(tmp_path, f'[[obstacle]]\nname = "o"\n{body}\n')
    with pytest.raises(BadInput, match=rf"{path}: obstacle 'o'\.{key}: found .*positive"):
        _load(path)


def test_scene_refuses_a_non_numeric_value(tmp_path):
    path = _scene(tmp_path, '[[obstacle]]\nname = "o"\ntype = "sphere"\nradius = 0.1\n'
                            'xyz = [0, "a", 0]\n')
    with pytest.raises(BadInput, match=r"obstacle 'o'\.xyz: found \[0, 'a', 0\]; expected a "
                                       r"list of 3 numbers"):
        _load(path)


def test_scene_refuses_a_missing_size_key(tmp_path):
    path = _scene(tmp_path, '[[obstacle]]\nname = "o"\ntype = "cylinder"\nradius = 0.1\n')
    with pytest.raises(BadInput, match=r"obstacle 'o': missing key 'length'; a cylinder takes "
                                       r"radius, length"):
        _load(path)


def test_scene_refuses_a_missing_mesh_naming_the_scene_and_the_mesh(tmp_path):
    path = _scene(tmp_path, '[[obstacle]]\nname = "shelf"\ntype = "mesh"\nfile = "no.stl"\n')
    with pytest.raises(BadInput, match=rf"{path}: obstacle 'shelf': mesh file "
                                       rf"{tmp_path / 'no.stl'}: not found"):
        _load(path)


@pytest.mark.parametrize(("content", "problem"), [
    (b"not a mesh", "not a mesh coal can read"),
    (b"", "the file is empty"),
])
def test_scene_refuses_an_unreadable_mesh_without_coal_internals(tmp_path, content, problem):
    (tmp_path / "bad.stl").write_bytes(content)
    path = _scene(tmp_path, '[[obstacle]]\nname = "shelf"\ntype = "mesh"\nfile = "bad.stl"\n')
    with pytest.raises(BadInput, match=rf"{path}: obstacle 'shelf': mesh file "
                                       rf"{tmp_path / 'bad.stl'}: {problem}") as err:
        _load(path)
    assert "assimp.cpp" not in str(err.value) and "Hint:" not in str(err.value)


def test_scene_resolves_a_mesh_relative_to_the_scene_file(tmp_path, monkeypatch):
    (tmp_path / "scenes").mkdir()
    (tmp_path / "scenes" / "tet.stl").write_text(TETRAHEDRON, encoding="utf-8")
    path = _scene(tmp_path, '[[obstacle]]\ntype = "mesh"\nfile = "tet.stl"\n',
                  "scenes/scene.toml")
    monkeypatch.chdir(tmp_path)  # the mesh is not in the working directory
    scene = _load(Path("scenes/scene.toml"))
    assert Path(scene.obstacles[0].file).resolve() == (path.parent / "tet.stl").resolve()


def test_load_scene_refuses_a_value_that_is_not_a_path():
    pytest.importorskip("pinocchio")
    from ifrecon.robot.scene import load_scene

    with pytest.raises(BadInput, match=r"scene: found int 5; expected a Scene or the path"):
        load_scene(5)  # type: ignore[arg-type]


def test_obstacle_refuses_a_negative_radius():
    pytest.importorskip("pinocchio")
    from ifrecon.robot.scene import Obstacle

    with pytest.raises(BadInput, match=r"obstacle 'ball': size: found \(-0\.1,\); expected 1 "
                                       r"finite positive number"):
        Obstacle("ball", "sphere", (-0.1,))


def test_clearance_model_refuses_a_negative_tool_radius(xarm):
    from ifrecon.robot.scene import ClearanceModel, Scene

    robot = copy.copy(xarm)
    robot.config = replace(xarm.config, tool_radius=-0.01)
    with pytest.raises(BadRobotConfig, match=r"tool_radius: found -0\.01; expected a finite "
                                             r"radius ≥ 0 \[m\]"):
        ClearanceModel(robot, Scene(()))


def test_clearance_along_refuses_a_path_of_the_wrong_width(xarm):
    from ifrecon.robot.scene import ClearanceModel, Scene

    with pytest.raises(BadInput, match=r"ClearanceModel\.along\(angles\): found shape \(4, 6\)"):
        ClearanceModel(xarm, Scene(())).along(np.zeros((4, 6)))


# ------------------------------------------------------------------ 8. filters and metrics
@pytest.mark.parametrize("order", [0, 2.5, "4", NAN])
def test_butterworth_refuses_a_bad_order(order):
    with pytest.raises(BadParameter, match=r"parameter order=.*: expected an integer ≥ 1"):
        butterworth(simple_demo(20), order=order)


@pytest.mark.parametrize("cutoff", [0.0, -1.0, NAN, INF, "2"])
def test_butterworth_refuses_a_bad_cutoff(cutoff):
    with pytest.raises(BadParameter, match=r"parameter cutoff_hz=.*: expected a frequency in "
                                           r"\(0, 50\) Hz"):
        butterworth(simple_demo(20), cutoff_hz=cutoff)


@pytest.mark.parametrize(("window", "polyorder", "name"), [
    (4, 2, "window"), (-1, 0, "window"), (3.5, 1, "window"), (5, -1, "polyorder"),
    (5, "2", "polyorder"),
])
def test_savgol_refuses_a_bad_window_or_order(window, polyorder, name):
    with pytest.raises(BadParameter, match=rf"parameter {name}="):
        savitzky_golay(simple_demo(20), window=window, polyorder=polyorder)


@pytest.mark.parametrize("lam", [-1.0, NAN, "1"])
def test_bspline_refuses_a_bad_smoothing_weight(lam):
    with pytest.raises(BadParameter, match=r"parameter lam=.*: expected a finite smoothing "
                                           r"weight ≥ 0"):
        bspline(simple_demo(20), lam=lam)


def test_smooth_refuses_an_option_the_method_does_not_take():
    with pytest.raises(BadParameter, match=r"parameter cutoff=2: expected an option of "
                                           r"butterworth: one of order, cutoff_hz"):
        smooth(simple_demo(20), "butterworth", cutoff=2)


def test_filters_refuse_a_path_instead_of_a_demonstration():
    with pytest.raises(BadParameter, match=r"demo='demo.csv'.*ifrecon\.load\(path\)"):
        butterworth("demo.csv")  # type: ignore[arg-type]


def test_metrics_refuse_params_of_the_wrong_type():
    with pytest.raises(BadParameter, match=r"parameter params=0\.1: expected a "
                                           r"ReconstructionParams"):
        active_dimensions(simple_demo(), 0.1)  # type: ignore[arg-type]


def test_demo_metrics_refuses_none():
    with pytest.raises(BadParameter, match=r"parameter demo=None: expected a Demonstration"):
        demo_metrics(None)  # type: ignore[arg-type]

