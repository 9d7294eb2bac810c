"""The raw check's verdict, kept without its per-sample arrays."""

import json

import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon import reconstruct
from ifrecon.feasibility.check import check_feasibility
from ifrecon.lift.feasibility_summary import FeasibilitySummary
from tests.lift.scripts import TILT_THEN_LOWER, from_home


@pytest.fixture(scope="module")
def raw(xarm):
    d = from_home(xarm, TILT_THEN_LOWER)
    far = d.position.copy()
    far[len(far) // 2:] += [2.0, 0.0, 0.0]  # out of reach from half-way on: a failure
    return d.with_(position=far)


@pytest.fixture(scope="module")
def report(xarm, raw):
    """The raw demonstration's check (a reach search from half-way on: checked once)."""
    return check_feasibility(raw, xarm)


def test_the_summary_says_what_the_report_says(raw, report):
    kept = FeasibilitySummary.of(report)
    assert not kept.feasible and kept.first_failure == report.first_failure
    assert (kept.reason, kept.verdict, kept.failure) == (report.reason, report.verdict,
                                                         report.failure)
    assert kept.summary() == report.summary() and kept.to_dict() == report.to_dict()
    assert str(kept) == str(report) and kept.samples == len(raw)


def test_the_summary_hands_out_copies(report):
    kept = FeasibilitySummary.of(report)
    kept.summary()["failure"]["row"] = -1
    assert kept.summary()["failure"]["row"] == kept.first_failure


def test_a_robot_aware_lift_reports_the_raw_check_it_made(xarm, raw, report):
    rec = reconstruct(raw, robot=xarm)
    assert isinstance(rec.raw_feasibility, FeasibilitySummary)
    assert rec.raw_feasibility.summary() == report.summary()
    assert json.loads(rec.to_json())["robot"]["raw"] == json.loads(json.dumps(report.summary()))
