"""ifrecon/learn/bc.py: behaviour cloning; and the ``ifrecon train`` command that runs it."""

import numpy as np
import pytest

from ifrecon import save
from ifrecon.cli import main
from ifrecon.exceptions import BadParameter
from ifrecon.learn.bc import leave_one_out, step_state, train
from ifrecon.learn.dataset import prepare_dataset


def test_trainer_fits_a_small_set_and_is_reproducible():
    pytest.importorskip("torch")
    from ifrecon.learn.bc import train

    rng = np.random.default_rng(0)
    s = rng.uniform(-1, 1, (512, 8))
    a = np.column_stack([np.sin(s[:, 0]), s[:, 1] * s[:, 2], *(0.5 * s[:, 3:8].T)])
    p1 = train(s, a, epochs=60, seed=3)
    p2 = train(s, a, epochs=60, seed=3)
    assert p1.losses[-1] < 0.02 * p1.losses[0]  # standardised MSE falls fifty-fold
    assert p1.losses == p2.losses
    np.testing.assert_array_equal(p1(s[:5]), p2(s[:5]))


def test_leave_one_out_scores_each_demo(dataset):
    pytest.importorskip("torch")
    from ifrecon.learn.bc import leave_one_out

    scores = leave_one_out(dataset, epochs=3, seed=0, augment=1)
    assert len(scores) == 3 and all(np.isfinite(scores)) and min(scores) >= 0


@pytest.mark.slow
def test_train_cli_scores_trains_saves_and_rolls_out(tmp_path, demo_folder, capsys):
    pytest.importorskip("torch")
    out = tmp_path / "policies"
    assert main(["train", str(demo_folder), "--robot", "xarm7", "--task", "cut-food",
                 "--epochs", "2", "--augment", "1", "--lift", "raw", "kinematic",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Table 4 on xarm7" in text and "cut-food on xarm7 - policy rollouts" in text
    assert "Food cut?" in text and "Within joint limits?" in text
    assert sorted(p.name for p in out.iterdir()) == [".ifrecon-output", "sip-puff_kinematic.pt",
                                                     "sip-puff_raw.pt"]


def test_train_cli_refuses_the_kinematic_lift_without_a_robot(tmp_path, demos, capsys):
    folder = tmp_path / "in"
    save(demos[0], folder / "d0.csv")
    assert main(["train", str(folder), "--lift", "kinematic"]) == 2
    assert "--robot" in capsys.readouterr().err


# ------------------------------------------------------------- train
@pytest.mark.parametrize("epochs", [0, 10_001])
def test_train_refuses_an_epoch_count_outside_its_range(epochs):
    with pytest.raises(BadParameter, match="epochs"):
        train(np.zeros((4, 8)), np.zeros((4, 7)), epochs=epochs)


def test_a_policy_never_asks_for_more_than_the_demonstrations_did():
    pytest.importorskip("torch")
    rng = np.random.default_rng(1)
    s = rng.uniform(-1, 1, (256, 8))
    a = rng.uniform(-0.5, 0.5, (256, 7))
    policy = train(s, a, epochs=2, seed=0)
    out = policy(rng.uniform(-50, 50, (200, 8)))  # far outside what it was trained on
    assert (out >= a.min(0)).all() and (out <= a.max(0)).all()
    assert (out == a.max(0)).any() or (out == a.min(0)).any()


def test_a_policy_reads_only_its_input_columns():
    pytest.importorskip("torch")
    rng = np.random.default_rng(2)
    s = rng.uniform(-1, 1, (128, 8))
    policy = train(s, rng.uniform(-1, 1, (128, 7)), epochs=1, inputs=(0, 1, 2))
    changed = s[:5].copy()
    changed[:, 3:] = 9.0
    np.testing.assert_array_equal(policy(changed), policy(s[:5]))


# ------------------------------------------------------------- leave_one_out
def test_leave_one_out_needs_two_episodes(pick_place):
    ds = prepare_dataset([pick_place], lift="raw")
    with pytest.raises(BadParameter, match="at least 2 episodes"):
        leave_one_out(ds, epochs=1)


# ------------------------------------------------------------- step_state
START = np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 0.0, 0.5])


def test_step_state_moves_the_tool_a_horizonth_of_the_pose_change():
    action = np.array([0.01, -0.02, 0.04, 0.0, 0.0, 0.4, 0.0])
    out = step_state(START, action, 0.0, horizon=4)
    np.testing.assert_allclose(out[:3], START[:3] + action[:3] / 4, atol=1e-15)
    np.testing.assert_allclose(out[3:6], [0.0, 0.0, 0.1], atol=1e-12)


def test_step_state_composes_the_rotation_with_the_one_from_the_start():
    state = START.copy()
    state[3:6] = [0.0, 0.0, 0.3]
    out = step_state(state, np.array([0, 0, 0, 0, 0, 0.2, 0.0]), 0.0)
    np.testing.assert_allclose(out[3:6], [0.0, 0.0, 0.5], atol=1e-12)


@pytest.mark.parametrize(("command", "gripper", "expected"), [
    (1.0, 0.0, 0.01), (0.5, 0.0, 0.01), (0.49, 0.5, 0.49), (0.0, 0.005, 0.0), (1.0, 1.0, 1.0),
])
def test_step_state_moves_the_gripper_at_most_one_step_toward_its_command(command, gripper,
                                                                         expected):
    state = START.copy()
    state[6] = gripper
    out = step_state(state, np.r_[np.zeros(6), command], 0.0, gripper_step=0.01)
    assert out[6] == pytest.approx(expected)


def test_step_state_advances_the_phase_and_stops_it_at_one():
    assert step_state(START, np.zeros(7), 0.25)[7] == pytest.approx(0.75)
    assert step_state(START, np.zeros(7), 0.75)[7] == 1.0


def test_step_state_leaves_the_state_it_is_given_unchanged():
    state = START.copy()
    step_state(state, np.ones(7), 0.1)
    np.testing.assert_array_equal(state, START)
