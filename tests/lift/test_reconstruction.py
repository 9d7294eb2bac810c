import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ifrecon import MergeOutcome, Reconstruction, reconstruct
from ifrecon.compare.metrics import active_dimensions
from ifrecon.core import quaternion as quat
from ifrecon.sim.synthetic import Sphere, staircase
from tests.helpers import runs

TOL = 1e-9


def _block_ends_match(rec: Reconstruction) -> None:
    raw, out = rec.raw, rec.demo
    np.testing.assert_array_equal(out.position[0], raw.position[0])
    for s in rec.segments:
        last_raw = s.raw_ranges[-1][1] - 1
        assert np.abs(out.position[s.stop - 1] - raw.position[last_raw]).max() <= TOL
        assert quat.angle_between(out.orientation[s.stop - 1], raw.orientation[last_raw]) <= TOL


def _run_lengths(values: np.ndarray) -> list[float]:
    keep = np.r_[True, np.abs(np.diff(values)) > 1e-9]
    return values[keep].tolist()


def _invariants(rec: Reconstruction) -> None:
    raw, out = rec.raw, rec.demo
    _block_ends_match(rec)
    assert out.duration <= raw.duration + 1e-12
    assert _run_lengths(out.gripper) == _run_lengths(raw.gripper)
    for s in rec.segments:
        if s.constraints and not s.merged:
            rows = np.concatenate([np.arange(a, b) for a, b in s.raw_ranges])
            # output samples follow the entry pose; segment 0's entry is raw sample 0
            own = slice(s.start + (1 if s.index == 0 else 0), s.stop)
            rows = rows[rows != 0] if s.index == 0 else rows
            np.testing.assert_array_equal(out.position[own], raw.position[rows])
            np.testing.assert_array_equal(out.orientation[own], raw.orientation[rows])
    # nothing lost: every kept raw sample belongs to exactly one final segment
    covered = np.concatenate([np.arange(a, b) for s in rec.segments for a, b in s.raw_ranges])
    dropped = np.concatenate([rec.cycling] + [np.arange(a, b) for a, b in rec.dropped])
    assert sorted(np.r_[covered, dropped].tolist()) == list(range(len(raw)))
    assert np.allclose(np.linalg.norm(out.orientation, axis=1), 1.0)
    _sources_hold(rec, covered)


def _sources_hold(rec: Reconstruction, covered: np.ndarray) -> None:
    """Each lifted sample comes from a kept raw sample, in order, as source_rows says."""
    raw, out, src = rec.raw, rec.demo, rec.source_rows
    assert len(src) == len(out) and src[0] == 0 and (np.diff(src) >= 0).all()
    assert set(src[1:].tolist()) <= set(covered.tolist())
    for s in rec.segments:
        own = slice(max(s.start, 1), s.stop)
        if not s.merged:  # kept as it was: the raw sample itself
            np.testing.assert_array_equal(out.position[own], raw.position[src[own]])
            np.testing.assert_array_equal(out.gripper[own], raw.gripper[src[own]])
        # merged or not, a sample's interval is its raw sample's (the clock the warp keeps)
        np.testing.assert_allclose(np.diff(out.time[own]), np.diff(raw.time[src[own]]),
                                   rtol=0, atol=1e-9)


def test_pick_and_place_invariants(pick_place):
    rec = reconstruct(pick_place)
    _invariants(rec)
    assert rec.count("accepted") > 0
    reasons = {r for b in rec.boundaries for r in b.reasons}
    assert {"task", "environment"} <= reasons


def test_a_merged_samples_source_is_the_longer_parts_sample_at_its_step(pick_place):
    rec = reconstruct(pick_place)
    merged = [s for s in rec.segments if s.merged]
    assert merged
    for s in merged:
        src = rec.source_rows[s.start + 1:s.stop]
        # its sources are raw samples of one of its parts, consecutive where that part's are
        parts = [set(range(a, b)) for a, b in s.raw_ranges]
        assert all(any(int(r) in p for p in parts) for r in src)
        assert len(src) < sum(b - a for a, b in s.raw_ranges)  # the shorter part's time goes


def test_a_lift_that_merges_nothing_maps_every_sample_to_itself():
    # every segment short (ε huge) yet moving: kept and never merged, so lifted == raw
    d = staircase([{"vx": 0.05}, {"vz": 0.04}, {"wx": 0.3}], "joystick", pause=0)
    rec = reconstruct(d, epsilon=10**6)
    assert rec.count("accepted") == 0 and len(rec.cycling) == 0 and not rec.dropped
    np.testing.assert_array_equal(rec.source_rows, np.arange(len(d)))
    np.testing.assert_array_equal(rec.demo.position, d.position)
    np.testing.assert_array_equal(rec.demo.time, d.time)


def test_constrained_segments_come_out_unchanged(pick_place):
    rec = reconstruct(pick_place)
    constrained = [s for s in rec.segments if s.constraints]
    assert constrained and all(not s.merged for s in constrained)
    _invariants(rec)


def test_joystick_keeps_a_y_then_x_sequence_inside_one_mode():
    # Figure 3, left: the joystick could move x and y together, so y-then-x was intended.
    d = runs([(1, 150, {"vy": 1e-3}), (1, 150, {"vx": 1e-3})], interface="joystick")
    rec = reconstruct(d)
    assert len(rec.segments) == 1 and rec.count("accepted") == 0
    np.testing.assert_array_equal(rec.demo.position, d.position)
    assert active_dimensions(rec.demo).sum(axis=1).max() == 1


def test_sip_puff_lifts_the_same_motion_to_two_dimensions():
    # Figure 3, right: under sip/puff y-then-x is an artefact of the interface.
    d = runs([(2, 150, {"vy": 1e-3}), (1, 150, {"vx": 1e-3})], interface="sip-puff")
    rec = reconstruct(d)
    assert len(rec.segments) == 1 and rec.count("accepted") == 1
    assert active_dimensions(rec.demo).sum(axis=1).max() == 2
    np.testing.assert_allclose(rec.demo.position[-1], d.position[-1], atol=TOL)
    assert rec.demo.duration < 0.6 * d.duration


def test_short_moving_segment_is_a_boundary():
    d = runs([(1, 150, {"vx": 1e-3}), (2, 20, {"vy": 1e-3}), (3, 150, {"vz": 1e-3})])
    rec = reconstruct(d)
    assert rec.count("accepted") == 0
    assert [s.constraints for s in rec.segments] == [(), ("short",), ()]
    _invariants(rec)


def test_a_merger_can_reject_and_the_pair_stays_sequential():
    def never(left, right, before=None):
        return MergeOutcome("rejected", (left, right), "joint4 beyond its limit at sample 7")

    d = runs([(1, 150, {"vx": 1e-3}), (2, 150, {"vy": 1e-3}), (3, 150, {"vz": 1e-3})])
    rec = reconstruct(d, merger=never)
    assert rec.count("rejected") == 2 and len(rec.segments) == 3
    reason = "interface-preserved: joint4 beyond its limit at sample 7"
    assert rec.boundaries[0].reasons == (reason,)
    np.testing.assert_array_equal(rec.demo.position, d.position)


def test_a_merger_can_split_and_the_split_boundary_stays():
    from ifrecon.lift.compose import head, merge_segments, tail

    def half(left, right, before=None):
        k = right.steps // 2
        return MergeOutcome("split", (merge_segments(left, head(right, k)), tail(right, k)),
                            "second half kept apart")

    d = runs([(1, 150, {"vx": 1e-3}), (2, 150, {"vy": 1e-3})])
    rec = reconstruct(d, merger=half)
    assert [r.decision for r in rec.log] == ["split"]
    assert len(rec.segments) == 2
    assert rec.boundaries[0].reasons == ("interface-preserved: second half kept apart",)
    _block_ends_match(rec)
    np.testing.assert_allclose(rec.demo.position[-1], d.position[-1], atol=TOL)
    assert rec.demo.duration < d.duration


def test_without_clearance_no_environment_constraint():
    d = runs([(1, 150, {"vx": 1e-3}), (2, 150, {"vy": 1e-3})])
    assert d.clearance is None
    assert reconstruct(d).demo.clearance is None


def test_interface_argument_rederives_the_mask():
    d = runs([(1, 150, {"vx": 1e-3}), (2, 150, {"vz": 1e-3})])
    rec = reconstruct(d, "joystick")
    assert rec.raw.interface.name == "joystick"
    assert rec.segments[0].dimensions == ("vx", "vy", "vz", "wz")


def test_result_prints_and_serialises(pick_place):
    import json

    rec = reconstruct(pick_place)
    text = str(rec)
    assert "Algorithm 2" in text and "task" in text
    data = json.loads(rec.to_json())
    assert data["merges"]["accepted"] == rec.count("accepted")
    assert len(data["segments"]) == len(rec.segments)


DIMS = ["vx", "vy", "vz", "wx", "wy", "wz"]


@st.composite
def scripts(draw):
    interface = draw(st.sampled_from(["sip-puff", "joystick"]))
    moves = []
    for _ in range(draw(st.integers(2, 9))):
        if draw(st.integers(0, 5)) == 0:
            moves.append({"g": float(draw(st.sampled_from([0.0, 1.0])))})
            continue
        dim = draw(st.sampled_from(DIMS))
        amount = draw(st.floats(-0.2, 0.2).filter(lambda v: abs(v) > 0.005))
        moves.append({dim: amount})
    obstacle = draw(st.booleans())
    return interface, moves, obstacle


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scripts(), st.integers(10, 150))
def test_property_invariants_hold_on_generated_demos(script, epsilon):
    interface, moves, obstacle = script
    obstacles = [Sphere((0.45, 0.05, 0.28), 0.02)] if obstacle else []
    d = staircase(moves, interface, obstacles=obstacles, pause=5)
    rec = reconstruct(d, epsilon=epsilon)
    _invariants(rec)
    raw_max = active_dimensions(d).sum(axis=1).max()
    assert raw_max <= d.interface.max_dimensions


def test_reconstruction_is_idempotent_on_its_output_blocks(pick_place):
    rec = reconstruct(pick_place)
    again = reconstruct(rec.demo)
    assert len(again.demo) <= len(rec.demo)
    np.testing.assert_allclose(again.demo.position[-1], pick_place.position[-1], atol=TOL)


@pytest.mark.parametrize("interface", ["sip-puff", "joystick"])
def test_lifted_demo_moves_more_dimensions_at_once(interface):
    from ifrecon.sim.synthetic import PICK_AND_PLACE

    d = staircase(PICK_AND_PLACE, interface)
    rec = reconstruct(d)
    assert active_dimensions(rec.demo).sum(axis=1).max() > d.interface.max_dimensions
