"""python -m fgtip.perceive [--object NAME|PATH.urdf] [--pose X,Y,YAW] [--seed S] [--noise on|off] [--json] [--rerun FILE.rrd]

Perceive the object in front of the robot from the cell's two depth cameras - the sim cell's
(hardware once its drivers exist) - and print a summary, or with --json the record of issue 4:
pivot, width, top height, push, press candidates and the planar CoM prior, in {B}, metres."""
from __future__ import annotations

import json
import math
import sys

from core.cli import OneLineParser, parse_pose
from core.errors import FgtipError
from fgtip.perception.pipeline import perceive
from scenes.objects import PAPER, load_spec
from scenes.show import capture_scene

PROG = "fgtip.perceive"


def parser():
    ap = OneLineParser(prog=f"python -m {PROG}", description=__doc__.split("\n\n")[1])
    ap.add_argument("--object", default="box", help=f"the sim scene's object: {', '.join(PAPER)} or a .urdf (default box)")
    ap.add_argument("--pose", default="0.45,0,0", metavar="X,Y,YAW", help="its frame {P} in {B}: x, y [m], yaw [rad]")
    ap.add_argument("--seed", type=int, default=0, help="camera noise seed")
    ap.add_argument("--noise", choices=("on", "off"), default="on")
    ap.add_argument("--json", action="store_true", help="print the JSON record instead of the summary")
    ap.add_argument("--rerun", metavar="FILE.rrd",
                    help="also write the clouds, footprint, pivot and candidates to a rerun recording")
    return ap


def summary(p) -> str:
    pt, ax = p.pivot_point, p.pivot_axis
    lines = [f"pivot      ({pt[0]:.4f}, {pt[1]:.4f}, {pt[2]:.4f}) m, axis ({ax[0]:.3f}, {ax[1]:.3f}, {ax[2]:.3f})"
             f"{'  (round footprint: the point nearest the robot)' if p.round_footprint else ''}",
             f"width      {1e3 * p.width:.1f} mm along x_O" if p.width is not None else "width      not seen (see the notes)",
             f"top        {1e3 * p.top_height:.1f} mm above the table, "
             f"{math.degrees(math.acos(min(1.0, p.top_normal[2]))):.1f} deg from level",
             f"push       at ({p.push_point[0]:.4f}, {p.push_point[1]:.4f}, {p.push_point[2]:.4f}) m towards "
             f"({p.push_direction[0]:.3f}, {p.push_direction[1]:.3f}, {p.push_direction[2]:.3f})",
             f"press      {len(p.press_candidates)} candidates, a = "
             + ", ".join(f"{1e3 * c.a:.0f}" for c in p.press_candidates) + " mm from the edge",
             f"x_c prior  {1e3 * p.x_c_prior[0]:.1f} +- {1e3 * p.x_c_prior[1]:.1f} mm (CoM anywhere over the footprint)",
             f"time       {p.timings_ms['total']:.0f} ms"]
    return "\n".join(lines + [f"note       {n}" for n in p.notes])


def main(argv: list[str] | None = None) -> int:
    try:
        a = parser().parse_args(argv)
        pose = parse_pose(a.pose)
        spec = load_spec(a.object)
        clouds = [c for _, _, c in capture_scene(spec, pose, a.seed, a.noise == "on")]
        p = perceive(clouds)
        if a.rerun:
            from fgtip.perception.record import save_perception
            try:
                save_perception(a.rerun, clouds, p)
            except Exception as e:  # rerun's own errors carry no common base class
                raise FgtipError(f"--rerun {a.rerun}: cannot write the recording ({e})") from None
    except FgtipError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    print(json.dumps(p.to_json(), indent=2) if a.json else summary(p))
    return 0


if __name__ == "__main__":
    sys.exit(main())
