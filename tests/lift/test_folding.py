"""Parts of merges kept folded: built again bit for bit, and a lift that takes merges back
gives the same output folded or not."""

import gc
import itertools

import numpy as np
import pytest

from ifrecon import reconstruct, save
from ifrecon.lift.apply_constraints import MergeOutcome
from ifrecon.lift.compose import head, merge_segments, tail
from ifrecon.lift.folding import FoldedMerge, FoldedStretch, Stretches, fold, indices_of, runs_of
from ifrecon.lift.segment import Segment, gather_segments, layout_by_mode
from tests.helpers import runs

SPEC = [(1, 40, {"vx": 1e-3}), (2, 1, {}), (3, 50, {"vz": 1e-3}), (4, 30, {"wz": 2e-3}),
        (5, 1, {}), (6, 45, {"wx": 2e-3})]
ARRAYS = ("t", "p", "q", "g", "c", "joints", "rows", "path_rows", "dims")


def _demo():
    d = runs(SPEC)
    return d.with_(clearance=np.linspace(0.4, 0.2, len(d)),
                   joints=np.random.default_rng(2).uniform(-2, 2, (len(d), 7)))


def _raw(demo):
    """Separate raw segments (the stage's kind), registered raw, and their stretches."""
    layout = layout_by_mode(demo)
    joints = [np.take(demo.joints, layout.path_index[a:b], axis=0)
              for a, b in zip(layout.path_start, layout.path_stop)]
    calls = []
    stretches = Stretches(demo.with_(joints=None),
                          lambda: calls.append(1) or np.array(demo.joints))
    segments = gather_segments(demo.with_(joints=None), layout, joints=joints, separate=True)
    stretches.register(segments)
    return segments, stretches, calls


def _same(a: Segment, b: Segment) -> None:
    for name in ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        if x is None or y is None:
            assert x is y, name
        else:
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), name
    assert (a.modes, a.short, a.first, a.ranges, a.describe()) == \
        (b.modes, b.short, b.first, b.ranges, b.describe())


def _copy(seg: Segment) -> Segment:
    """The segment's values, in arrays of its own (to compare against once it is gone)."""
    arrays = {n: None if getattr(seg, n) is None else np.array(getattr(seg, n))
              for n in ARRAYS if n != "dims"}
    return Segment(modes=seg.modes, dims=np.array(seg.dims), short=seg.short, first=seg.first,
                   parts=seg.parts, **arrays)


def test_a_raw_segment_unfolds_to_the_arrays_it_had_with_its_raw_joints_taken_again():
    segments, stretches, calls = _raw(_demo())
    expected = [_copy(s) for s in segments]
    folded = [fold(s, stretches, "base") for s in segments]
    assert all(isinstance(f, FoldedStretch) and f.joints is None for f in folded)
    del segments
    gc.collect()
    for f, want in zip(folded, expected):
        _same(f.unfold(), want)
    assert calls == [1]  # the raw joints are taken again once, not per segment


@pytest.mark.parametrize("index", [[], [5], [3, 4, 5, 9, 10, 2, 2, 3], list(range(-3, 40)),
                                   [7, 6, 5]])
def test_indices_kept_as_runs_come_back_as_they_were(index):
    index = np.array(index, dtype=np.int64)
    runs = runs_of(index)
    back = indices_of(runs)
    assert back.dtype == np.int64 and back.tolist() == index.tolist()
    assert len(runs) == (1 + int(np.count_nonzero(np.diff(index) != 1)) if len(index) else 0)


def test_a_folded_raw_segment_keeps_its_indices_as_a_few_runs():
    segments, stretches, _ = _raw(_demo())
    for s in segments:
        f = fold(s, stretches, "base")
        assert len(f.row_runs) == len(s.ranges)  # its raw ranges, not its rows
        assert len(f.path_runs) <= len(s.ranges) + 1


def test_a_merge_unfolds_to_the_path_it_had_and_keeps_its_parts_folded():
    segments, stretches, _ = _raw(_demo())
    one = merge_segments(segments[0], segments[1], "base")
    two = merge_segments(one, segments[2], "base")
    expected = _copy(two)
    folded = fold(two, stretches, "base")
    assert isinstance(folded, FoldedMerge) and isinstance(folded.parts[0], FoldedMerge)
    del segments, one, two
    gc.collect()
    again = folded.unfold()
    _same(again, expected)
    assert again.parts == folded.parts  # still folded: built again only when taken apart
    _same(again.parts[0].unfold(), _copy(merge_segments(*(p.unfold() for p in
                                                          folded.parts[0].parts), "base")))


def test_tracked_joints_stay_with_a_folded_stretch():
    segments, stretches, calls = _raw(_demo())
    piece = tail(segments[1], 10)  # a stretch, not one of the registered raw segments
    tracked = Segment(**{**piece.__dict__, "joints": np.full((piece.steps + 1, 7), 0.5)})
    folded = fold(tracked, stretches, "base")
    del tracked
    gc.collect()
    assert isinstance(folded, FoldedStretch)
    np.testing.assert_array_equal(folded.unfold().joints, 0.5)
    assert calls == []


def test_a_part_that_is_still_alive_unfolds_to_itself():
    segments, stretches, _ = _raw(_demo())
    merged = merge_segments(segments[0], segments[1], "base")
    folded = fold(merged, stretches, "base")
    assert folded.unfold() is merged
    assert [p.unfold() for p in folded.parts] == segments[:2]  # identity, not a copy


def test_a_stretch_of_a_composed_path_is_kept_as_it_is():
    segments, stretches, _ = _raw(_demo())
    merged = merge_segments(segments[0], segments[1], "base")
    piece = head(merged, 5)
    assert fold(piece, stretches, "base") is piece


# ------------------------------------------------------------------ the whole lift, on an arm
@pytest.fixture(scope="module")
def pick(xarm):
    from ifrecon.sim.synthetic import PICK_AND_PLACE, staircase

    p, q = xarm.fk(xarm.home)
    return staircase(PICK_AND_PLACE, "sip-puff", start_position=p, start_orientation=q,
                     speed=0.05)


def _lift(xarm, demo, monkeypatch, *, folded, fail_walk, reject):
    """reconstruct(demo, robot=xarm): the final walk's first ``fail_walk`` checks forced to
    fail (so that merges are taken back) and Algorithm 2's candidates ``reject`` rejected."""
    import ifrecon.lift.kinematic_lift as stage
    from ifrecon.feasibility.check import Failure
    from ifrecon.lift.kinematic_merger import KinematicMerger

    rebuilt = {"stretch": 0, "merge": 0}
    with monkeypatch.context() as m:
        if not folded:
            m.setattr(KinematicMerger, "_folded", lambda self, merged: merged)
        for cls, key in ((FoldedStretch, "stretch"), (FoldedMerge, "merge")):
            def unfold(self, real=cls.unfold, key=key):
                rebuilt[key] += self.kept() is None
                return real(self)
            m.setattr(cls, "unfold", unfold)
        walk, real_judge = itertools.count(), stage.judge

        def judge(*args, **kwargs):
            if next(walk) < fail_walk:
                return Failure(0, "limit", "forced by the test")
            return real_judge(*args, **kwargs)

        m.setattr(stage, "judge", judge)
        candidates, real_call = itertools.count(), KinematicMerger.__call__

        def call(self, left, right, before=None):
            if next(candidates) in reject:
                return MergeOutcome("rejected", (left, right), "forced by the test")
            return real_call(self, left, right, before)

        m.setattr(KinematicMerger, "__call__", call)
        rec = reconstruct(demo, robot=xarm)
    return rec, rebuilt


@pytest.mark.parametrize(("fail_walk", "reject"), [(1, ()), (2, ()), (3, (1,)), (4, (0, 3))])
def test_taking_merges_back_gives_the_same_lift_folded_or_not(xarm, pick, monkeypatch,
                                                                tmp_path, fail_walk, reject):
    whole, _ = _lift(xarm, pick, monkeypatch, folded=False, fail_walk=fail_walk,
                     reject=reject)
    lean, rebuilt = _lift(xarm, pick, monkeypatch, folded=True, fail_walk=fail_walk,
                          reject=reject)
    assert any(r.reason.startswith("final check") for r in whole.log)  # merges taken back
    assert rebuilt["stretch"] or rebuilt["merge"]  # ... from folded parts
    assert lean.demo.equals(whole.demo)
    assert lean.to_json() == whole.to_json() and str(lean) == str(whole)
    save(whole.demo, tmp_path / "whole.csv")
    save(lean.demo, tmp_path / "lean.csv")
    assert (tmp_path / "whole.csv").read_bytes() == (tmp_path / "lean.csv").read_bytes()
