"""Boundaries read back from a lifted file are the ones the lift reported."""

from ifrecon import load, reconstruct, save
from ifrecon.lift.boundaries import read_boundaries


def test_a_lifted_file_shows_the_lifts_own_boundaries_and_reasons(tmp_path, pick_place):
    rec = reconstruct(pick_place, epsilon=50)
    f = tmp_path / "lifted.csv"
    save(rec.demo, f)
    back = read_boundaries(load(f), rec.params)
    assert [s for s, _ in back] == [b.sample for b in rec.boundaries]
    for (_, got), b in zip(back, rec.boundaries):
        if "short" not in b.reasons:  # a file does not record which segments were short
            assert got == (b.reasons or ("interface-preserved",))
    assert any("task" in r for _, r in back) and any("environment" in r for _, r in back)


def test_an_unlifted_demo_has_a_boundary_at_every_mode_switch(pick_place):
    back = read_boundaries(pick_place)
    switches = (pick_place.mode[1:] != pick_place.mode[:-1]).sum()
    assert len(back) == switches
