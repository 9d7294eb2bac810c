"""ifrecon/learn/dataset.py: prepare_dataset; and the pairs of a simulated task.

The pair and look-ahead tests on simulated demos test ifrecon/core/dataset.py (exact cases
are in tests/core/test_dataset.py); they use the learn tests' simulated demos.
"""

import numpy as np
import pytest

from ifrecon.core.dataset import (
    ACTION_NAMES,
    GRIPPER_HORIZON,
    HORIZON,
    STATE_NAMES,
    actions_of,
    gripper_command,
    lookahead,
    states_of,
)
from ifrecon.exceptions import BadParameter
from ifrecon.learn.dataset import prepare_dataset
from tests.conftest import simple_demo


def test_pairs_are_state_and_the_pose_a_horizon_ahead(demos):
    d = demos[0]
    s, a = states_of(d), actions_of(d)
    assert s.shape == (len(d), len(STATE_NAMES)) and a.shape == (len(d), len(ACTION_NAMES))
    j = lookahead(len(d), HORIZON)
    np.testing.assert_allclose(s[:, :3] + a[:, :3], s[j, :3], atol=1e-12)
    np.testing.assert_allclose(a[-1, :6], 0.0, atol=1e-12)  # the last sample: stay
    np.testing.assert_array_equal(a[:, 6], gripper_command(d.gripper)[
        lookahead(len(d), GRIPPER_HORIZON)])
    assert s[0, 7] == 0.0 and s[-1, 7] == 1.0


def test_gripper_command_behind_a_ramped_gripper():
    g = np.array([0.0, 0.0, 0.3, 0.6, 1.0, 1.0, 0.5, 0.0, 0.0])
    np.testing.assert_array_equal(gripper_command(g), [0, 1, 1, 1, 1, 0, 0, 0, 0])


def test_lookahead_stops_at_the_last_sample_and_rejects_a_bad_horizon():
    np.testing.assert_array_equal(lookahead(5, 2), [2, 3, 4, 4, 4])
    from ifrecon.exceptions import BadParameter
    with pytest.raises(BadParameter, match="horizon"):
        lookahead(5, 0)


def test_prepare_dataset_lifts_and_gives_verdicts(dataset, demos):
    assert len(dataset.episodes) == 3 and all(e.feasible for e in dataset.episodes)
    assert sum(len(e.demo) for e in dataset.episodes) < sum(len(d) for d in demos)
    assert len(dataset.states) == sum(len(e.demo) for e in dataset.episodes)
    raw = prepare_dataset(demos, lift="raw")
    assert raw.episodes[0].feasible is None and len(raw.states) > len(dataset.states)


@pytest.mark.parametrize("lift", ["none", "Raw", ""])
def test_prepare_dataset_refuses_an_unknown_lift(lift):
    with pytest.raises(BadParameter, match="raw, paper or kinematic"):
        prepare_dataset([simple_demo(20)], lift=lift)


def test_prepare_dataset_refuses_the_kinematic_lift_without_a_robot():
    with pytest.raises(BadParameter, match="a robot for lift='kinematic'"):
        prepare_dataset([simple_demo(20)], lift="kinematic")


def test_prepare_dataset_refuses_a_bad_horizon_before_lifting(pick_place):
    calls = []
    with pytest.raises(BadParameter, match="horizon"):
        prepare_dataset([pick_place], lift="paper", horizon=0, progress=calls.append)
    assert calls == []


def test_prepare_dataset_raw_keeps_each_demo_as_it_is_without_verdicts(pick_place):
    ds = prepare_dataset([pick_place, simple_demo(20)], lift="raw", task="pick")
    assert ds.episodes[0].demo is pick_place and ds.episodes[1].demo.equals(simple_demo(20))
    assert [(e.feasible, e.reason, e.task) for e in ds.episodes] == [(None, "", "pick")] * 2
    assert ds.lift == "raw" and ds.horizon == HORIZON


def test_prepare_dataset_paper_lift_lifts_each_demo(pick_place):
    ds = prepare_dataset([pick_place], lift="paper")
    assert ds.episodes[0].demo.is_lifted and not pick_place.is_lifted
    assert ds.episodes[0].source == pick_place.source


def test_prepare_dataset_reports_progress_once_per_demo(pick_place):
    calls = []
    prepare_dataset([pick_place, simple_demo(20), simple_demo(30)], lift="raw",
                    progress=calls.append)
    assert calls == [1, 1, 1]


def test_prepare_dataset_builds_its_actions_with_the_horizon_given(pick_place):
    ds = prepare_dataset([pick_place], lift="raw", horizon=3)
    np.testing.assert_array_equal(ds.actions, actions_of(pick_place, 3))
    assert ds.horizon == 3
