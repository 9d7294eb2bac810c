"""ifrecon/learn/augment.py: noise-perturbed training pairs."""

import numpy as np
import pytest

from ifrecon.core.dataset import lookahead
from ifrecon.exceptions import BadParameter
from ifrecon.learn.augment import perturbed_pairs
from ifrecon.learn.dataset import prepare_dataset
from tests.conftest import simple_demo


def test_perturbed_pairs_point_back_to_the_demonstrated_path(dataset):
    from ifrecon.learn.augment import perturbed_pairs

    s, a = perturbed_pairs(dataset, 2, position_sigma=0.01, phase_sigma=0.05, seed=1,
                           exclude=0)
    kept = [k for k in range(3) if k != 0]
    n = sum(len(dataset.episodes[k].demo) for k in kept)
    assert len(s) == len(a) == 3 * n
    clean, noisy = s[:n], s[n:]
    np.testing.assert_array_equal(clean, dataset.states[dataset.episode_index != 0])
    # the position noise alone (a phase shift also moves a copy along the path, by as much
    # as the demonstration moves in 5 % of its duration)
    s0, _ = perturbed_pairs(dataset, 2, position_sigma=0.01, phase_sigma=0.0, seed=1, exclude=0)
    copied = np.concatenate([np.tile(dataset.states[dataset.episode_index == k][:, :3], (2, 1))
                             for k in kept])  # each episode's copies follow one another
    assert 0.009 < np.std(s0[n:, :3] - copied) < 0.011
    d = dataset.episodes[kept[0]].demo
    j = lookahead(len(d), dataset.horizon)
    m = len(d)
    np.testing.assert_allclose(noisy[:m, :3] + a[n:n + m, :3], d.position[j], atol=1e-12)
    assert ((noisy[:, 7] >= 0) & (noisy[:, 7] <= 1)).all()


@pytest.fixture(scope="module")
def small(pick_place):
    return prepare_dataset([pick_place, simple_demo(40)], lift="raw")


def test_no_copies_are_the_clean_pairs(small):
    s, a = perturbed_pairs(small, 0)
    np.testing.assert_array_equal(s, small.states)
    np.testing.assert_array_equal(a, small.actions)


def test_an_excluded_episode_contributes_no_pairs(small):
    s, _ = perturbed_pairs(small, 2, exclude=1)
    assert len(s) == 3 * len(small.episodes[0].demo)


def test_the_same_seed_gives_the_same_pairs_and_another_seed_others(small):
    a1, a2, b = (perturbed_pairs(small, 1, seed=k)[0] for k in (4, 4, 5))
    np.testing.assert_array_equal(a1, a2)
    assert not np.array_equal(a1, b)


def _as_recorded(ds, copies):
    """The clean states, then each episode's states ``copies`` times (the pairs' order)."""
    return np.concatenate([ds.states] + [ds.episode(k)[0] for k in range(len(ds.episodes))
                                         for _ in range(copies)])


def test_the_gripper_state_is_never_perturbed(small):
    s, _ = perturbed_pairs(small, 3, position_sigma=0.1, rotation_sigma=0.5, phase_sigma=0.2)
    np.testing.assert_array_equal(s[:, 6], _as_recorded(small, 3)[:, 6])


def test_without_phase_noise_the_phase_is_as_demonstrated(small):
    s, _ = perturbed_pairs(small, 2)
    np.testing.assert_array_equal(s[:, 7], _as_recorded(small, 2)[:, 7])


@pytest.mark.parametrize("kwargs", [{"copies": -1}, {"copies": 1, "position_sigma": -0.1},
                                    {"copies": 1, "rotation_sigma": -1.0},
                                    {"copies": 1, "phase_sigma": -0.5}])
def test_negative_copies_or_noise_are_refused(small, kwargs):
    with pytest.raises(BadParameter):
        perturbed_pairs(small, **kwargs)
