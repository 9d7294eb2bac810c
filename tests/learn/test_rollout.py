"""ifrecon/learn/rollout.py: rolling a policy out on the simulated arm, and its checks."""

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="the robots extra (pin) is not installed")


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
