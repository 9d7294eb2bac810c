"""ifrecon/io/robomimic.py: the robomimic HDF5 export."""

import json

import numpy as np
import pytest

from ifrecon.core.dataset import Episode, build
from tests.conftest import simple_demo
from tests.io.simulated import simulated_export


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


@pytest.fixture(scope="module")
def checked():
    """Three episodes: feasible, infeasible, and never checked."""
    return build([Episode(simple_demo(20), "a.csv", True), Episode(simple_demo(25), "b.csv", False),
                  Episode(simple_demo(30), None, None)], "paper", horizon=4)


def test_each_demo_records_its_verdict_and_source(checked, tmp_path):
    h5py = pytest.importorskip("h5py")
    from ifrecon.io.robomimic import to_robomimic

    out = to_robomimic(checked, tmp_path / "rm.hdf5")
    with h5py.File(out, "r") as f:
        assert [f[f"data/demo_{k}"].attrs["feasible"] for k in range(3)] == [1, 0, -1]
        assert [f[f"data/demo_{k}"].attrs["source"] for k in range(2)] == ["a.csv", "b.csv"]


def test_the_observations_split_the_state_into_its_named_parts(checked, tmp_path):
    h5py = pytest.importorskip("h5py")
    from ifrecon.io.robomimic import to_robomimic

    out = to_robomimic(checked, tmp_path / "rm.hdf5")
    s, _ = checked.episode(1)
    with h5py.File(out, "r") as f:
        obs = f["data/demo_1/obs"]
        joined = np.hstack([obs[k][()] for k in ("eef_pos", "eef_rotvec", "gripper", "phase")])
    np.testing.assert_array_equal(joined, s)


def test_env_args_name_the_environment_and_the_dataset_settings(checked, tmp_path):
    h5py = pytest.importorskip("h5py")
    from ifrecon.io.robomimic import to_robomimic

    out = to_robomimic(checked, tmp_path / "rm.hdf5", env_name="kitchen")
    with h5py.File(out, "r") as f:
        env = json.loads(f["data"].attrs["env_args"])
        assert f.attrs["generator"].startswith("ifrecon")
    assert env["env_name"] == "kitchen"
    assert env["type"] == 2  # robomimic's EnvType.GYM_TYPE: 1 robosuite, 2 gym (0 is none)
    kwargs = env["env_kwargs"]
    assert (kwargs["lift"], kwargs["fps"], kwargs["horizon"]) == ("paper", checked.fps, 4)
    assert "rotation vector" in kwargs["actions"] and "delta" in kwargs["actions"]


def test_every_demo_has_what_robomimics_loaders_read(checked, tmp_path):
    # robomimic's SequenceDataset (without caching) reads obs, next_obs, actions, rewards and
    # dones of each demo and num_samples; get_dataset_info the env_args and the mask keys
    h5py = pytest.importorskip("h5py")
    from ifrecon.io.robomimic import to_robomimic

    out = to_robomimic(checked, tmp_path / "rm.hdf5")
    with h5py.File(out, "r") as f:
        for k in range(3):
            g = f[f"data/demo_{k}"]
            n = g.attrs["num_samples"]
            assert set(g) == {"obs", "next_obs", "actions", "rewards", "dones", "states"}
            assert set(g["obs"]) == set(g["next_obs"]) == {
                "eef_pos", "eef_rotvec", "gripper", "phase", "commanded"}
            for key in g["obs"]:
                assert len(g["obs"][key]) == len(g["next_obs"][key]) == n
                np.testing.assert_array_equal(g["next_obs"][key][:-1], g["obs"][key][1:])
            rewards, dones = g["rewards"][()], g["dones"][()]
            assert rewards.shape == dones.shape == (n,)
            assert rewards[-1] == 1 and dones[-1] == 1 and not rewards[:-1].any()
            assert not dones[:-1].any() and g["states"].shape == (n, 8)
            np.testing.assert_array_equal(g["obs/commanded"][()],
                                          checked.episodes[k].demo.mask[:n])
        masks = {key: [m.decode() for m in f["mask"][key][()]] for key in f["mask"]}
        assert sorted(masks["train"] + masks["valid"]) == masks["all"]
        assert masks["valid"] == ["demo_2"] and not set(masks["train"]) & set(masks["valid"])
        assert json.loads(f["data"].attrs["tasks"]) == [""]


def test_an_earlier_export_is_replaced_only_with_overwrite(checked, tmp_path):
    pytest.importorskip("h5py")
    from ifrecon.exceptions import OutputRefused
    from ifrecon.io.robomimic import to_robomimic

    out = to_robomimic(checked, tmp_path / "rm.hdf5")
    with pytest.raises(OutputRefused, match="overwrite=True"):
        to_robomimic(checked, out)
    assert to_robomimic(checked, out, overwrite=True) == out


@pytest.mark.slow  # out of the default run (issue 14: under 4 minutes); make test runs it
def test_a_simulated_export_has_the_simulators_state_after_the_arms(tmp_path, simulated_folder):
    # the objects' poses (the simulator's state) follow the 8 low-dimensional numbers in
    # `states`, and stand alone as obs/environment_state, as the LeRobot export writes them
    h5py = pytest.importorskip("h5py")
    sims = simulated_folder
    out = simulated_export(sims, tmp_path, "robomimic", "rm.hdf5")
    from ifrecon.io import load
    from ifrecon.learn.dataset import prepare_dataset

    episode = prepare_dataset([load(next(sims.glob("*.csv")))], lift="paper").episodes[0]
    assert episode.environment is not None
    with h5py.File(out, "r") as f:
        g = f["data/demo_0"]
        n = g.attrs["num_samples"]
        states, env = g["states"][()], g["obs/environment_state"][()]
        assert states.shape == (n, 8 + 7) and json.loads(g.attrs["objects"]) == ["cup"]
        np.testing.assert_array_equal(states[:, 8:], env)
        np.testing.assert_allclose(env, episode.environment.values[:n], atol=1e-12)
        np.testing.assert_array_equal(g["next_obs/environment_state"][()][:-1], env[1:])
        assert "object's pose" in json.loads(f["data"].attrs["env_args"])["env_kwargs"]["state"]
