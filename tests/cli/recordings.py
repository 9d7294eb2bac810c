"""Recordings of several episodes for the batch tests: short simulated demonstrations in a
real MCAP bag (rosbags' writer, tests/io/bags.py) and in a LeRobot v3 dataset
(tests/io/lerobot_datasets.py)."""

from pathlib import Path

SECONDS = 3.0  # [s] of each simulated demonstration, so that the lifts stay quick
TOPICS = {"pose": "/tool_pose", "gripper": "/gripper", "mode": "/control_mode",
          "episode": "/episode", "rate": 100, "interface": "sip-puff"}
"""The bag's topic map (as a dict; :func:`topics_toml` as a file)."""


def topics_toml() -> str:
    return "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in TOPICS.items())


def short_demos(robot, tasks=("pour", "stir", "peg-in-hole", "cut-food")):
    """The first :data:`SECONDS` of a simulated demonstration of each task (no joints)."""
    from tests.helpers import simulated

    out = []
    n = round(SECONDS * 100)
    fields = ("time", "position", "orientation", "gripper", "mode", "mask", "clearance")
    for k, task in enumerate(tasks):
        demo, _, _ = simulated(task, "sip-puff", robot.name, k)
        out.append(demo.with_(joints=None, **{f: getattr(demo, f)[:n] for f in fields
                                              if getattr(demo, f) is not None}))
    return out


def write_bag(path: Path, demos) -> Path:
    """The demonstrations one after the other (1 s apart) in an MCAP bag, with an episode
    topic naming each."""
    from tests.io.bags import BagWriter

    w = BagWriter("mcap")
    start = 0.0
    for k, d in enumerate(demos):
        w.number(start, "/episode", "std_msgs/msg/String", f"e{k}")
        for t, p, q, g, m in zip(d.time, d.position, d.orientation, d.gripper, d.mode,
                                 strict=True):
            w.pose_stamped(start + t, "/tool_pose", start + t, p, q)
            w.number(start + t, "/gripper", "std_msgs/msg/Float64", float(g))
            w.number(start + t, "/control_mode", "std_msgs/msg/Int32", int(m))
        start += float(d.time[-1]) + 1.0
    return w.write(path)


def features() -> dict:
    """The LeRobot dataset's feature map, as a dict (what its TOML file holds)."""
    import tomllib

    from tests.io.lerobot_datasets import MAP

    return tomllib.loads(MAP) | {"interface": "sip-puff"}
