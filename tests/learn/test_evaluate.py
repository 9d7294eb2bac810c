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


def test_the_report_says_why_each_failed_rollout_failed_by_its_first_failed_check():
    from ifrecon.learn.evaluate import LearnResult, report

    stopped = {"Overall success?": False, "Collision free?": False,
               "Within joint limits?": False, "Food cut?": False}
    hit = {**stopped, "Within joint limits?": True}
    res = LearnResult(
        "cut-food", "joystick", "kinematic", 3, checks={"Overall success?": False},
        rollouts=[stopped, hit, {**hit, "Collision free?": True, "Overall success?": True}],
        failures=[{"Within joint limits?": "the command at step 567 needs joint2 beyond its "
                                           "limit: the controller stopped the arm",
                   "Collision free?": "collision: tool inside 'table' at row 116 (-0.7 mm)"},
                  {"Collision free?": "collision: link5 inside 'table' at row 9 (-3.1 mm)"},
                  {}],
        data=[{"Overall success?": True}] * 3)
    table = report([res], "xarm7").split("Why policies fail on xarm7")[1]
    row = next(line for line in table.splitlines() if line.startswith("cut-food"))
    assert row.split()[:5] == ["cut-food", "joystick", "kinematic", "2/3", "3/3"]
    # the stopped arm is told by its limit, not by the collision that came before it
    assert "1x Within joint limits?: needs joint2 beyond its limit;" in row
    assert row.endswith("1x Collision free?: link5 inside 'table'")


def test_each_rollout_is_of_a_policy_that_never_saw_the_demo_left_out(monkeypatch, demos):
    """Leave-one-out, asserted on the data: the policy rolled out in demo k's place (from demo
    k's start, the arm's home) was trained on every other demo's pairs and on none of k's
    (a state and its action; the idle start at home, the same in every demo, is no demo's
    own)."""
    import numpy as np

    from ifrecon.learn import bc
    from ifrecon.learn import evaluate as ev
    from ifrecon.robot.model import load_robot
    from ifrecon.sim.simulate import Attempt, ProtocolResult

    arm = load_robot("xarm7")
    protocol = ProtocolResult("cut-food", "sip-puff", "xarm7",
                              [Attempt(d, True, {}) for d in demos])
    learned, rolled = {}, []
    real_train = bc.train

    def train(states, actions, **kwargs):  # the trainer itself, on the pairs it is given
        policy = real_train(states, actions, **{**kwargs, "epochs": 1})
        # the policy is kept with its pairs: a freed policy's id could be reused by the next
        # one, which would then overwrite its pairs (a failure that came and went with the
        # garbage collector's timing)
        learned[id(policy)] = (policy, np.c_[states, actions])
        return policy

    def roll(policy, t, robot):
        rolled.append(id(policy))
        return type("R", (), {"checks": {"Overall success?": True}, "limit_row": None,
                              "why": {}})()

    monkeypatch.setattr(ev, "LIFTS", ("raw",))
    monkeypatch.setattr(ev, "run_protocol", lambda *a, **k: protocol)
    monkeypatch.setattr(bc, "train", train)
    monkeypatch.setattr(ev, "rollout", roll)
    (res,) = ev.evaluate_pair("cut-food", "sip-puff", "xarm7", 0, 1)
    assert res.held_out and len(rolled) == len(demos) == 3
    ds = ev.prepare_dataset(demos, robot=arm, lift="raw", task="cut-food")
    pairs = [{row.tobytes() for row in np.c_[ds.episode(j)]} for j in range(len(demos))]
    for k, policy in enumerate(rolled):
        seen = {row.tobytes() for row in learned[policy][1]}
        others = set().union(*(p for j, p in enumerate(pairs) if j != k))
        assert others <= seen  # every other demo's pairs were learned
        assert len(pairs[k] - others) > 1000  # demo k's own pairs (all but the idle start)
        assert not (pairs[k] - others) & seen  # and none of them was
        np.testing.assert_allclose(demos[k].joints[0], arm.home, atol=1e-12)


def test_a_pair_with_one_demonstration_says_its_policy_was_not_held_out():
    from ifrecon.learn.evaluate import LearnResult

    one = {"Overall success?": True}
    alone = LearnResult("pour", "sip-puff", "raw", 1, rollouts=[one], held_out=False)
    assert alone.passed("Overall success?") == "1/1 (not held out)"
    held = LearnResult("pour", "joystick", "raw", 2, rollouts=[one, {}])
    assert held.passed("Overall success?") == "1/2"


def test_the_comparison_with_the_appendix_flags_sub_goals_off_the_papers_by_a_quarter():
    from ifrecon.learn.evaluate import LearnResult, appendix_comparison

    ok = {"Overall success?": True, "Collision free?": True, "Within joint limits?": True,
          "Cereal picked up?": True, "Cereal in bowl?": True}
    stopped = {**ok, "Overall success?": False, "Within joint limits?": False,
               "Cereal in bowl?": False}
    raw = LearnResult("pour", "sip-puff", "raw", 4, rollouts=[ok, ok, ok, stopped])
    lifted = LearnResult("pour", "joystick", "kinematic", 4, rollouts=[ok, ok, stopped, stopped])
    rows = appendix_comparison([raw, lifted,
                                LearnResult("my-task", "joystick", "raw", 2, rollouts=[ok])])
    # 3 of 4 against the paper's mark: off by exactly a quarter, not flagged
    assert rows[0] == ["pour", "sip-puff", "raw", "3/4", "yes", "-"]
    # the paper's reconstructed joystick policy exceeded a joint limit ("---" for the bowl):
    # ours 2 of 4 within the limits, 2 of 4 in the bowl, both off its 0 by a half
    assert rows[1] == ["pour", "joystick", "kinematic", "2/4", "no",
                       "Within joint limits? 2/4 / no; Cereal in bowl? 2/4 / ---"]
    assert len(rows) == 2  # no table of the paper's for my-task


def test_evaluate_reprints_an_earlier_runs_report_and_refuses_other_files(tmp_path, capsys):
    import dataclasses
    import json

    from ifrecon.cli import main
    from ifrecon.learn.evaluate import LearnResult

    ok = {"Overall success?": True, "Robot whisked?": True}
    res = LearnResult("stir", "joystick", "raw", 2, mse=[0.1, 0.3], checks=ok,
                      rollouts=[ok, ok], failures=[{}, {}])
    path = tmp_path / "eval.json"
    path.write_text(json.dumps({"robot": "jaco2", "results": [dataclasses.asdict(res)]}))
    assert main(["evaluate", "--report", str(path)]) == 0
    out = capsys.readouterr().out
    assert "Table 4 on jaco2" in out and "0.2*" in out and "Against the paper's Appendix" in out
    path.write_text('{"results": [3]}')
    assert main(["evaluate", "--report", str(path)]) == 2
    assert "results[0]: found int" in capsys.readouterr().err
    path.write_text("not json")
    assert main(["evaluate", "--report", str(path)]) == 2
    assert "found no JSON" in capsys.readouterr().err
