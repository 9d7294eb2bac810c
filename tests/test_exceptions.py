"""ifrecon.exceptions: messages carry their data; every error survives pickling."""

import pickle

import numpy as np
import pytest

import ifrecon.exceptions as exc
from ifrecon.exceptions import (
    BadDemonstration,
    BadInput,
    BadInterfaceFile,
    BadParameter,
    BadPolicyFile,
    BadRobotConfig,
    FrameNotFound,
    IfreconError,
    MissingDependency,
    OutputFailed,
    OutputRefused,
    RequestRefused,
    RetimingFailed,
    RobotNotFound,
    ServiceError,
    ServiceTimedOut,
    UnknownInterface,
    WorkerLost,
    plain,
)

EXAMPLES = {
    IfreconError: IfreconError("something"),
    BadInput: BadInput("bad"),
    BadDemonstration: BadDemonstration("x", 3, "nan", "finite values", "d.csv", 6),
    UnknownInterface: UnknownInterface("puff", ["joystick", "sip-puff"], "d.csv"),
    BadInterfaceFile: BadInterfaceFile("i.toml", "no [modes] table"),
    BadParameter: BadParameter("delta", np.float64(-1.5), "a finite value ≥ 0 [m]"),
    RobotNotFound: RobotNotFound("xarm9", ["jaco2", "xarm7"]),
    FrameNotFound: FrameNotFound("nose", "xarm7", ["link7", "tcp"]),
    BadRobotConfig: BadRobotConfig("r.toml", "no urdf"),
    BadPolicyFile: BadPolicyFile("p.pt", "not a torch file"),
    MissingDependency: MissingDependency("the viewer", "viz"),
    OutputRefused: OutputRefused("o.csv", "is the input o.csv"),
    OutputFailed: OutputFailed("/ro/o.csv", "read-only file system"),
    RetimingFailed: RetimingFailed("demo.csv", "TOPP-RA found no parametrisation"),
    ServiceError: ServiceError(None, "cannot reach http://127.0.0.1:1 (connection refused)"),
    RequestRefused: RequestRefused(422, "request: 'robot' is None"),
    ServiceTimedOut: ServiceTimedOut(504, "the request took over 300 s"),
    WorkerLost: WorkerLost(3, -9),
}


def _all_subclasses(cls):
    for sub in cls.__subclasses__():
        yield sub
        yield from _all_subclasses(sub)


def test_every_error_of_the_module_has_an_example_here():
    defined = {c for c in [IfreconError, *_all_subclasses(IfreconError)]
               if c.__module__ == exc.__name__}
    assert defined == set(EXAMPLES)


@pytest.mark.parametrize("cls", list(EXAMPLES), ids=lambda c: c.__name__)
def test_every_error_pickles_round_trip_with_its_data(cls):
    err = EXAMPLES[cls]
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is cls
    assert str(back) == str(err) and back.args == err.args
    assert {k: plain(v) for k, v in vars(back).items()} == \
        {k: plain(v) for k, v in vars(err).items()}


@pytest.mark.parametrize("cls", list(EXAMPLES), ids=lambda c: c.__name__)
def test_every_error_is_an_ifrecon_error(cls):
    assert isinstance(EXAMPLES[cls], IfreconError)


def test_input_errors_are_bad_input_and_a_missing_dependency_or_failed_retiming_is_not():
    bad = {c for c in EXAMPLES if issubclass(c, BadInput)}
    assert set(EXAMPLES) - bad == {IfreconError, MissingDependency, RetimingFailed,
                                   ServiceError, ServiceTimedOut, WorkerLost}


def test_a_refused_request_is_bad_input_with_the_servers_message_and_status():
    err = EXAMPLES[RequestRefused]
    assert isinstance(err, BadInput) and isinstance(err, ServiceError)
    assert (err.status, err.detail) == (422, "request: 'robot' is None")
    assert str(err) == "server: request: 'robot' is None (HTTP 422)"


def test_bad_demonstration_names_source_field_row_and_line():
    err = EXAMPLES[BadDemonstration]
    assert str(err) == "d.csv: field 'x' row 3 (line 6): found nan; expected finite values"
    assert (err.field, err.row, err.found, err.expected, err.source, err.line) == \
        ("x", 3, "nan", "finite values", "d.csv", 6)


def test_bad_demonstration_of_a_whole_field_has_no_row():
    err = BadDemonstration("time", None, "1 sample(s)", "at least 2 samples")
    assert str(err) == "field 'time': found 1 sample(s); expected at least 2 samples"


def test_bad_demonstration_line_is_shown_only_with_a_row():
    assert "line" not in str(BadDemonstration("time", None, "a", "b", "d.csv", 4))


def test_located_returns_a_copy_that_names_the_file_and_line():
    err = BadDemonstration("mode", 1, "9", "a mode of the interface")
    where = err.located("d.csv", 4)
    assert str(where) == "d.csv: field 'mode' row 1 (line 4): found 9; expected a mode of " \
        "the interface"
    assert err.source is None and err.line is None


def test_located_without_a_source_keeps_the_one_it_had():
    err = BadDemonstration("mode", 1, "9", "a mode", source="a.csv")
    assert err.located(None).source == "a.csv"


def test_unknown_interface_lists_the_available_ones_and_where():
    err = EXAMPLES[UnknownInterface]
    assert str(err) == "unknown interface 'puff' (d.csv): give one of joystick, sip-puff or " \
        "the path of an interface TOML file"
    assert "()" not in str(UnknownInterface("puff", ["joystick"]))


def test_bad_parameter_prints_numpy_values_as_plain_numbers():
    err = EXAMPLES[BadParameter]
    assert str(err) == "parameter delta=-1.5: expected a finite value ≥ 0 [m]"
    assert (err.name, err.value, err.expected) == ("delta", -1.5, "a finite value ≥ 0 [m]")


def test_robot_and_frame_not_found_list_what_is_available():
    assert str(EXAMPLES[RobotNotFound]) == "unknown robot 'xarm9'. Available robots: jaco2, " \
        "xarm7; or give the path of a robot TOML file"
    assert str(EXAMPLES[FrameNotFound]) == "robot 'xarm7' has no frame 'nose'. Available " \
        "frames: link7, tcp"


def test_file_errors_start_with_the_path():
    for cls in (BadInterfaceFile, BadRobotConfig, BadPolicyFile, OutputRefused, OutputFailed):
        assert str(EXAMPLES[cls]).startswith(f"{EXAMPLES[cls].path}: "), cls


def test_output_failed_says_the_place_cannot_be_written():
    assert str(EXAMPLES[OutputFailed]) == "/ro/o.csv: cannot write here (read-only file system)"


def test_missing_dependency_says_what_to_install():
    assert str(EXAMPLES[MissingDependency]) == "the viewer needs the optional dependencies of " \
        "ifrecon[viz]: install them with `pip install 'ifrecon[viz]'`"


@pytest.mark.parametrize(("value", "shown"), [
    (np.float64(1.5), "1.5"), (np.int64(3), "3"), (np.bool_(True), "True"),
    (np.array([1.0, 2.0]), "[1.0, 2.0]"), (np.array(2.5), "2.5"), ("x", "'x'"),
    ([1, 2], "[1, 2]"), (None, "None"),
])
def test_plain_shows_numpy_values_as_python_ones(value, shown):
    assert plain(value) == shown
