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


def test_each_rollout_is_of_a_policy_that_never_saw_the_demo_left_out(monkeypatch, pick_place):
    """Leave-one-out rollouts: demo k's policy is trained without demo k, scored on it, and
    rolled out; the collision slack is the training demos' own deepest penetration."""
    import numpy as np

    from ifrecon.learn import evaluate as ev
    from ifrecon.learn.dataset import prepare_dataset
    from ifrecon.sim.simulate import Attempt, ProtocolResult

    demos = [pick_place.with_(clearance=np.full(len(pick_place), c), source=f"d{k}")
             for k, c in enumerate((0.05, -0.002, 0.03))]
    protocol = ProtocolResult("stir", "joystick", "xarm7",
                              [Attempt(d, True, {}) for d in demos])
    trained, scored, rolled = [], [], []

    class Policy:
        def __init__(self, exclude):
            self.exclude = exclude

    def train(ds, exclude=None, **kwargs):
        trained.append(exclude)
        return Policy(exclude)

    def mse(policy, states):
        scored.append((policy.exclude, len(states)))
        return 0.1

    def roll(policy, task, robot, min_clearance):
        rolled.append((policy.exclude, min_clearance))
        return type("R", (), {"checks": {"Overall success?": policy.exclude != 0},
                              "limit_row": None})()

    monkeypatch.setattr(ev, "run_protocol", lambda *a, **k: protocol)
    monkeypatch.setattr(ev, "prepare_dataset",
                        lambda d, robot, lift, task: prepare_dataset(d, lift="raw"))
    monkeypatch.setattr(ev, "train_dataset", train)
    monkeypatch.setattr(ev, "heldout_mse", mse)
    monkeypatch.setattr(ev, "rollout", roll)
    (res, *_) = ev.evaluate_pair("stir", "joystick", "xarm7", 0, 1)
    assert trained[:3] == [0, 1, 2] and res.held_out
    assert [e for e, _ in scored[:3]] == [0, 1, 2] and all(n == len(pick_place)
                                                        for _, n in scored[:3])
    # the policy without demo 1 never learned its -2 mm: its slack is from demos 0 and 2
    assert rolled[:3] == [(0, -0.002), (1, 0.03), (2, -0.002)]
    assert res.passed("Overall success?") == "2/3" and res.checks["Overall success?"]
