"""ifrecon/learn/policy_file.py: saving a policy and loading it back."""

import numpy as np
import pytest

from ifrecon.exceptions import BadPolicyFile, OutputRefused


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


@pytest.fixture(scope="module")
def policy():
    pytest.importorskip("torch")
    from ifrecon.learn.bc import train

    rng = np.random.default_rng(0)
    p = train(rng.uniform(-1, 1, (64, 8)), rng.uniform(-1, 1, (64, 7)), epochs=1,
              inputs=(0, 1, 2, 7), horizon=7, episode_length=123.0)
    p.meta.update(lift="raw", task="pour", nested={"not": "kept"})
    return p


def test_a_policy_keeps_its_training_record_but_only_plain_values(policy, tmp_path):
    from ifrecon.learn.policy_file import load_policy, save_policy

    back = load_policy(save_policy(policy, tmp_path / "p.pt"))
    assert back.meta == {"lift": "raw", "task": "pour"}
    assert back.losses == policy.losses and back.inputs == (0, 1, 2, 7)
    assert (back.horizon, back.episode_length) == (7, 123.0)
    np.testing.assert_array_equal(back.low, policy.low)
    np.testing.assert_array_equal(back.high, policy.high)


def test_a_torch_file_that_is_not_a_policy_is_refused(tmp_path):
    torch = pytest.importorskip("torch")
    from ifrecon.learn.policy_file import load_policy

    torch.save({"weights": torch.zeros(3)}, tmp_path / "other.pt")
    with pytest.raises(BadPolicyFile, match="a torch file, but not an ifrecon policy"):
        load_policy(tmp_path / "other.pt")


def test_a_policy_of_another_format_version_is_refused(policy, tmp_path):
    import torch

    from ifrecon.learn.policy_file import load_policy, save_policy

    path = save_policy(policy, tmp_path / "p.pt")
    payload = torch.load(path, weights_only=True)
    torch.save({**payload, "version": 99}, path)
    with pytest.raises(BadPolicyFile, match="version 99, this ifrecon reads version 1"):
        load_policy(path)


def test_weights_that_do_not_fit_their_layers_are_refused(policy, tmp_path):
    import torch

    from ifrecon.learn.policy_file import load_policy, save_policy

    path = save_policy(policy, tmp_path / "p.pt")
    payload = torch.load(path, weights_only=True)
    torch.save({**payload, "layers": [4, 32, 7]}, path)
    with pytest.raises(BadPolicyFile, match="do not fit layers"):
        load_policy(path)


def test_save_policy_replaces_an_earlier_policy_only_with_overwrite(policy, tmp_path):
    from ifrecon.learn.policy_file import save_policy

    path = save_policy(policy, tmp_path / "p.pt")
    with pytest.raises(OutputRefused, match="overwrite=True"):
        save_policy(policy, path)
    assert save_policy(policy, path, overwrite=True) == path


def test_save_policy_never_replaces_a_file_that_is_not_a_policy(policy, tmp_path):
    from ifrecon.learn.policy_file import save_policy

    mine = tmp_path / "mine.pt"
    mine.write_bytes(b"my own checkpoint")
    with pytest.raises(OutputRefused, match="not written by ifrecon"):
        save_policy(policy, mine, overwrite=True)
    assert mine.read_bytes() == b"my own checkpoint"
