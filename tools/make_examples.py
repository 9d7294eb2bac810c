"""Regenerate the example demonstrations shipped in ``ifrecon/data/``.

Run: ``python tools/make_examples.py``. The files are deterministic; CI checks that the
shipped files equal what this script makes (tests/test_examples.py).
"""

from __future__ import annotations

from pathlib import Path

from ifrecon import save
from ifrecon.sim.synthetic import (
    PICK_AND_PLACE,
    PICK_AND_PLACE_JOYSTICK,
    PLACE_OBSTACLE,
    staircase,
)

DATA = Path(__file__).resolve().parent.parent / "ifrecon" / "data"


def examples() -> dict[str, object]:
    """File name → demonstration, for every shipped example."""
    return {
        "pick_and_place_sip_puff.csv": staircase(
            PICK_AND_PLACE, "sip-puff", obstacles=[PLACE_OBSTACLE]),
        "pick_and_place_joystick.csv": staircase(
            PICK_AND_PLACE_JOYSTICK, "joystick", obstacles=[PLACE_OBSTACLE]),
    }


if __name__ == "__main__":
    for name, demo in examples().items():
        save(demo, DATA / name)  # type: ignore[arg-type]
        print(f"wrote {DATA / name}")
