"""Plain-text tables for the command line and for ``__str__`` of result objects."""

from __future__ import annotations


def format_table(header: list[str], rows: list[list[str]], title: str = "") -> str:
    """Left-aligned columns separated by two spaces, with a rule under the header.

    A row shorter than the header is padded with empty cells.
    """
    rows = [r + [""] * (len(header) - len(r)) for r in rows]
    widths = [len(h) for h in header]
    for row in rows:
        widths = [max(w, len(c)) for w, c in zip(widths, row)]
    def line(cells: list[str]) -> str:
        return "  ".join(c.ljust(w) for c, w in zip(cells, widths)).rstrip()
    out = [title] if title else []
    out += [line(header), "  ".join("-" * w for w in widths)]
    out += [line(r) for r in rows]
    return "\n".join(out) + "\n"
