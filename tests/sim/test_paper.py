"""The paper's published results, transcribed for side-by-side reports."""

import pytest

from ifrecon.sim import paper

TABLES = {"TABLE1": paper.TABLE1, "RAW_TIME": paper.RAW_TIME, "RAW_DIST": paper.RAW_DIST,
          "CHANGE": paper.CHANGE, "SUCCESSES": paper.SUCCESSES}


def test_a_value_prints_as_mean_plus_minus_std():
    assert paper.fmt((4.4, 0.8)) == "4.4 ± 0.8"
    assert paper.fmt((2.5, 0.0)) == "2.5 ± 0.0"


def test_a_value_without_a_std_prints_its_mean_alone():
    assert paper.fmt((37.9, None)) == "37.9"


@pytest.mark.parametrize("name", sorted(TABLES))
def test_every_table_covers_both_interfaces_and_the_six_tasks(name):
    table = TABLES[name]
    assert set(table) == {"joystick", "sip-puff"}
    for rows in table.values():
        assert set(rows) == set(paper.TASK_ORDER)


def test_a_single_demonstration_has_no_std():
    # sip/puff pour: one successful demonstration, so Tables 2 and 3 give no spread
    assert paper.SUCCESSES["sip-puff"]["pour"] == 1
    assert paper.RAW_TIME["sip-puff"]["pour"][1] is None
    assert paper.RAW_DIST["sip-puff"]["pour"][1] is None
