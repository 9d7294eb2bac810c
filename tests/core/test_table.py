"""ifrecon.core.table: the plain-text layout of every table the package prints."""

from ifrecon.core.table import format_table


def test_columns_are_as_wide_as_their_widest_cell_two_spaces_apart():
    text = format_table(["a", "bb"], [["xyz", "1"], ["q", "22"]])
    assert text == "a    bb\n---  --\nxyz  1\nq    22\n"


def test_a_title_comes_first_on_its_own_line():
    assert format_table(["h"], [["v"]], title="T") == "T\nh\n-\nv\n"


def test_a_short_row_is_padded_with_empty_cells_and_not_trailing_spaces():
    text = format_table(["a", "b", "c"], [["1"]])
    assert text == "a  b  c\n-  -  -\n1\n"


def test_a_wide_header_sets_the_width_of_its_rule():
    text = format_table(["value"], [["1"], ["22"]])
    assert text.splitlines() == ["value", "-----", "1", "22"]


def test_no_rows_gives_the_header_and_its_rule():
    assert format_table(["x", "yy"], []) == "x  yy\n-  --\n"


def test_every_line_is_left_aligned_on_the_same_column_starts():
    text = format_table(["name", "n"], [["a", "1"], ["longer", "12345"]])
    starts = {line.index(cell) for line, cell in zip(text.splitlines()[2:], ("1", "12345"))}
    assert starts == {len("longer") + 2}
