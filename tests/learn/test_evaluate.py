"""ifrecon/learn/evaluate.py: the Table 4 and sub-goal report."""

import re

import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")


def test_evaluation_report_lays_out_table4_and_subgoals_beside_the_paper():
    from ifrecon.learn.evaluate import LIFTS, LearnResult, report

    results = [LearnResult("stir", i, lift, 5, mse=[0.5, 0.25],
                           checks={"Overall success?": lift == "kinematic",
                                   "Robot whisked?": True})
               for i in ("joystick", "sip-puff") for lift in LIFTS]
    text = report(results, "xarm7")
    assert "Table 4 on xarm7" in text and "0.375*" in text and "0.375 " in text
    assert "0.004 / 9e-05 / 0.002 / 0.0002" in text  # the paper's Table 4 row
    assert "stir on xarm7 - policy rollouts" in text and "Robot whisked?" in text


def test_subgoal_tables_keep_every_column_beside_the_shorter_paper_row():
    from ifrecon.learn.evaluate import LIFTS, LearnResult, report

    results = [LearnResult("pour", i, lift, 5, checks={"Overall success?": True})
               for i in ("joystick", "sip-puff") for lift in LIFTS]
    table = report(results, "xarm7").split("pour on xarm7 - policy rollouts")[1]
    assert "kinematic joy  kinematic sip" in table
    assert table.splitlines()[3].split()[-6:] == ["yes"] * 6


def test_a_result_without_scores_shows_x_and_a_task_without_rollouts_no_table():
    from ifrecon.learn.evaluate import LIFTS, LearnResult, report

    results = [LearnResult("my-task", "joystick", lift, 1) for lift in LIFTS]
    text = report(results, "jaco2")
    row = next(line for line in text.splitlines() if line.startswith("my-task"))
    assert row.split()[1:4] == ["x", "x", "x"]
    assert "policy rollouts" not in text


def test_the_report_has_a_column_for_each_lift_and_interface_present_only():
    from ifrecon.learn.evaluate import LearnResult, report

    results = [LearnResult("pour", "sip-puff", "raw", 5, mse=[0.1])]
    head, _, row = report(results, "xarm7").splitlines()[1:4]
    assert re.split(r"\s{2,}", head) == ["task", "raw sip", "paper raw joy/sip, recon. joy/sip"]
    assert row.split()[:2] == ["pour", "0.1"]
