"""Before policy training (issue 7): datasets, exports, behaviour cloning, rollouts."""

import json

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")

from ifrecon import save
from ifrecon.cli import main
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
from ifrecon.learn.dataset import prepare_dataset
from ifrecon.sim.simulate import run_protocol


@pytest.fixture(scope="module")
def demos():
    return [a.demo for a in run_protocol("cut-food", "sip-puff", "xarm7", seed=2,
                                         successes=3).successes]


@pytest.fixture
def demo_folder(tmp_path, demos):
    folder = tmp_path / "in"
    for k, d in enumerate(demos):
        save(d, folder / f"d{k}.csv")
    return folder


@pytest.fixture(scope="module")
def dataset(demos):
    return prepare_dataset(demos, robot="xarm7", lift="kinematic", task="cut food")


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


def test_perturbed_pairs_point_back_to_the_demonstrated_path(dataset):
    from ifrecon.learn.augment import perturbed_pairs

    s, a = perturbed_pairs(dataset, 2, position_sigma=0.01, phase_sigma=0.05, seed=1,
                           exclude=0)
    kept = [k for k in range(3) if k != 0]
    n = sum(len(dataset.episodes[k].demo) for k in kept)
    assert len(s) == len(a) == 3 * n
    clean, noisy = s[:n], s[n:]
    np.testing.assert_array_equal(clean, dataset.states[dataset.episode_index != 0])
    assert 0.005 < np.std(noisy[:, :3] - np.tile(clean[:, :3], (2, 1))) < 0.015
    d = dataset.episodes[kept[0]].demo
    j = lookahead(len(d), dataset.horizon)
    m = len(d)
    np.testing.assert_allclose(noisy[:m, :3] + a[n:n + m, :3], d.position[j], atol=1e-12)
    assert ((noisy[:, 7] >= 0) & (noisy[:, 7] <= 1)).all()


def test_prepare_dataset_lifts_and_gives_verdicts(dataset, demos):
    assert len(dataset.episodes) == 3 and all(e.feasible for e in dataset.episodes)
    assert sum(len(e.demo) for e in dataset.episodes) < sum(len(d) for d in demos)
    assert len(dataset.states) == sum(len(e.demo) for e in dataset.episodes)
    raw = prepare_dataset(demos, lift="raw")
    assert raw.episodes[0].feasible is None and len(raw.states) > len(dataset.states)


def test_lerobot_export_round_trips(dataset, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    from ifrecon.io.lerobot import to_lerobot

    out = to_lerobot(dataset, tmp_path / "lerobot", robot_type="xarm7")
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["total_episodes"] == 3
    assert info["features"]["observation.state"]["names"] == list(STATE_NAMES)
    table = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    np.testing.assert_allclose(np.array(table["observation.state"]), dataset.states, atol=1e-6)
    np.testing.assert_allclose(np.array(table["action"]), dataset.actions, atol=1e-6)
    assert table["episode_index"] == dataset.episode_index.tolist()
    eps = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pydict()
    assert sum(eps["length"]) == info["total_frames"] == len(dataset.states)
    assert eps["tasks"][0] == ["cut food"]


def test_robomimic_export_round_trips(dataset, tmp_path):
    h5py = pytest.importorskip("h5py")
    from ifrecon.io.robomimic import to_robomimic

    out = to_robomimic(dataset, tmp_path / "rm.hdf5")
    with h5py.File(out, "r") as f:
        assert f["data"].attrs["total"] == len(dataset.states)
        assert json.loads(f["data"].attrs["env_args"])["env_kwargs"]["lift"] == "kinematic"
        for k in range(3):
            s, a = dataset.episode(k)
            g = f[f"data/demo_{k}"]
            np.testing.assert_array_equal(g["obs/eef_pos"][()], s[:, :3])
            np.testing.assert_array_equal(g["actions"][()], a)
            assert g.attrs["num_samples"] == len(a) and g.attrs["feasible"] == 1
        assert [n.decode() for n in f["mask/all"][()]] == ["demo_0", "demo_1", "demo_2"]


def test_export_cli(tmp_path, demo_folder, capsys):
    pytest.importorskip("h5py")
    out = tmp_path / "x.hdf5"
    assert main(["export", str(demo_folder), "--format", "robomimic", "-o", str(out)]) == 0
    assert "3 episodes" in capsys.readouterr().out and out.is_file()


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


def test_a_saved_policy_loads_back_and_acts_the_same(dataset, tmp_path):
    pytest.importorskip("torch")
    from ifrecon.learn.bc import train_dataset
    from ifrecon.learn.policy_file import load_policy, save_policy

    policy = train_dataset(dataset, epochs=1, augment=1, seed=0)
    path = save_policy(policy, tmp_path / "p.pt")
    back = load_policy(path)
    np.testing.assert_array_equal(back(dataset.states[:20]), policy(dataset.states[:20]))
    assert back.horizon == dataset.horizon and back.inputs == policy.inputs
    assert back.meta["lift"] == "kinematic" and back.episode_length == policy.episode_length


def test_a_file_that_is_not_a_policy_is_named_in_the_error(tmp_path):
    pytest.importorskip("torch")
    from ifrecon.exceptions import BadPolicyFile
    from ifrecon.learn.policy_file import load_policy

    bad = tmp_path / "notes.pt"
    bad.write_text("hello")
    with pytest.raises(BadPolicyFile, match="notes.pt: not a torch file"):
        load_policy(bad)
    with pytest.raises(BadPolicyFile, match="no such file"):
        load_policy(tmp_path / "missing.pt")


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


def test_leave_one_out_scores_each_demo(dataset):
    pytest.importorskip("torch")
    from ifrecon.learn.bc import leave_one_out

    scores = leave_one_out(dataset, epochs=3, seed=0, augment=1)
    assert len(scores) == 3 and all(np.isfinite(scores)) and min(scores) >= 0


def test_rollout_checks_pass_on_replay_and_fail_on_a_bad_policy(demos):
    from ifrecon.learn.rollout import Replay, rollout

    good = rollout(Replay(demos[0]), "cut-food", "xarm7")
    assert good.success and all(good.checks.values()), good.checks

    def drift(state):
        return np.array([0.002, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])

    drift.episode_length = 600
    bad = rollout(drift, "cut-food", "xarm7")
    assert not bad.success and not bad.checks["Food cut?"]

    def fold(state):  # pull the tool toward the base and down: joint4 runs into its limit
        return np.array([-0.002, 0.0, -0.0015, 0.0, 0.0, 0.0, 0.0])

    fold.episode_length = 600
    folded = rollout(fold, "cut-food", "xarm7")
    assert not folded.checks["Within joint limits?"] and folded.limit_row is not None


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
