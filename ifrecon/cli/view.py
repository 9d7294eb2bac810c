"""``ifrecon view IN``: look at a demonstration on the robot, live or as a static page."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from ifrecon.cli.common import seconds
from ifrecon.cli.convert import INPUT_HELP, add_recording_args
from ifrecon.exceptions import BadInput


def add_parser(sub: Any) -> None:
    """Register the command."""
    p = sub.add_parser(
        "view", help="show a demonstration on the robot in meshcat (live or as HTML)",
        description="Animate the arm through a demonstration (its recorded or tracked joints), "
        "framed on its paths, with a translucent ghost of the raw demonstration given by "
        "--compare, tool paths (raw black, smoothed green, reconstructed magenta; with --lift "
        "each segment coloured by the lift's decision), segment boundaries coloured by "
        "reason, the verdict on the robot (the first failing row, the arm there with the "
        "failing link in red; for a feasible demo the joint nearest its limit and the least "
        "singular moment) and the scene's obstacles. --html writes a self-contained page "
        "with a legend, toggles and plots over time beside the 3-D view; otherwise a meshcat "
        "server is started and its URL printed.",
    )
    p.add_argument("input", metavar="IN", help=INPUT_HELP)
    p.add_argument("--compare", metavar="FILE", action="append", default=[],
                   help="a demonstration to compare, shown as a ghost arm and a path with a "
                   "toggle; the first is the raw demonstration of a lifted IN (its "
                   "boundaries are marked); repeat for more (each its own colour)")
    p.add_argument("--lift", choices=("paper", "kinematic"),
                   help="lift IN first (the paper's lift, or the kinematics-aware one on "
                   "--robot) and show the lift with IN as its raw demonstration: the "
                   "decisions on each segment, the boundaries' reasons")
    p.add_argument("--camera", choices=("three-quarter", "front", "side", "top"),
                   default="three-quarter", help="where the camera looks from (default: "
                   "three-quarter); it is framed on the paths")
    p.add_argument("--robot", required=True, metavar="xarm7|jaco2|NAME|FILE.toml",
                   help="the arm: a shipped robot, an example-robot-data name or a TOML file")
    p.add_argument("--frame", metavar="NAME", help="frame the poses are of (default: tool)")
    p.add_argument("--scene", metavar="FILE",
                   help="obstacles to draw (TOML or JSON; default: the scene file IN's "
                   "'# scene:' names, as ifrecon simulate writes)")
    p.add_argument("--interface", metavar="NAME|FILE.toml",
                   help="interface of files that do not record one")
    p.add_argument("--html", "-o", "--output", dest="html", metavar="OUT.html",
                   help="write a self-contained page instead of serving")
    add_recording_args(p, "one episode is shown (--episode)")
    p.add_argument("--episode", type=int, default=0, metavar="K",
                   help="with --topics or --features: the episode to show (0-based, "
                   "default 0)")
    p.add_argument("--seconds", type=seconds, default=None,
                   help="serve for this long, then exit (default: until Ctrl-C)")
    p.add_argument("--delta", type=float, default=None,
                   help="clearance [m] below which a boundary counts as environmental")
    p.add_argument("--force", action="store_true",
                   help="replace an existing page that ifrecon wrote")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Execute the command."""
    from ifrecon.cli.common import claim
    from ifrecon.core.demonstration import Demonstration
    from ifrecon.core.params import ReconstructionParams
    from ifrecon.io import load_trajectory
    from ifrecon.lift.boundaries import read_boundaries
    from ifrecon.robot.scene import recorded_scene
    from ifrecon.viz.show import show

    inputs = (args.input, *args.compare, args.scene, args.interface)
    if args.html:
        claim(args.html, args, inputs, kind=".html")
    if args.topics or args.features:
        from ifrecon.cli.convert import load_robot_arg, read_episode, recording_episodes

        robot = load_robot_arg(args.robot)
        episodes = recording_episodes(args.input, args.topics, robot, args.frame,
                                      args.interface, args.features)
        if not 0 <= args.episode < len(episodes):
            raise BadInput(f"{args.input}: --episode {args.episode}; the recording has "
                           f"episodes 0 … {len(episodes) - 1}")
        demo = read_episode(episodes[args.episode], robot, args.frame)
    else:
        demo = load_trajectory(args.input, args.interface)
    compared = [load_trajectory(f, args.interface) for f in args.compare]
    scene = args.scene or recorded_scene(demo)
    params = ReconstructionParams().updated(delta=args.delta)
    shown: Any = demo
    raw = None
    if args.lift:
        from ifrecon.lift.reconstruction import reconstruct

        if not isinstance(demo, Demonstration):
            raise BadInput(f"{args.input}: --lift needs a demonstration with its control "
                           "modes and gripper")
        shown = reconstruct(demo, params=params, scene=scene, frame=args.frame,
                            robot=args.robot if args.lift == "kinematic" else None)
    elif compared:
        raw, compared = compared[0], compared[1:]
    boundaries = None
    if not args.lift and isinstance(demo, Demonstration) and raw is not None:
        boundaries = read_boundaries(demo, params)
    others = [(str(f), d) for f, d in zip(args.compare[len(args.compare) - len(compared):],
                                          compared)]
    view = show(shown, args.robot, compare=raw, scene=scene, frame=args.frame,
                serve=not args.html, boundaries=boundaries, camera=args.camera,
                others=others)
    if args.html:
        path = view.save_html(args.html, title=f"ifrecon: {args.input}", overwrite=args.force,
                              inputs=tuple(p for p in inputs if p))
        print(f"wrote {path}")
        return 0
    print(f"meshcat: {view.url}  (Ctrl-C to stop)", flush=True)
    try:
        deadline = None if args.seconds is None else time.monotonic() + args.seconds
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.2)
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr)
    finally:
        view.close()
    return 0
