"""python -m fgtip.session [--driver sim] [--object box|heart|flashlight|monitor|PATH.urdf] [--pose X,Y,YAW]
[--trials N] [--seed S] [--pivots 1|2] [--x-c MEAN[,SD]] [--noise on|off] [--out DIR] [--viewer]
python -m fgtip.session --driver hardware --cell CELL.toml [--dry-run] [--yes] [--object NAME] [--trials N] ...
python -m fgtip.session --resume DIR [OPTIONS]

Estimate an object's mass, CoM height, CoM distance from its edge and table friction in the cell:
perceive, push once (Mode 1), press-and-pull over the near edge and (two pivots) the far one,
estimate, report. Writes DIR/report.json, report.html, recording.rrd and the trial directory.

Exit status: 0 complete; 2 bad input; 3 limited (an estimate is only a bound or missing: the
object did not slide, did not tip, or m is not identified - the report says which); 4 a trial
failed (a fault: its partial data and a report with its status are kept); 130 / 143 interrupted by
SIGINT / SIGTERM (the finger retreats, the running attempt's streams go under attempts/, the
report says "interrupted"; a second signal does not cut that short: kill -9 force-quits)."""
from __future__ import annotations

import os
import sys
import time

from core.cli import OneLineParser, UsageError, mean_sd, parse_pose, quiet_native_stderr
from core.errors import FgtipError, Interrupted
from core.outcomes import SessionStatus
from core.trial.writer import write_json
from drivers.cell import CellError, load_cell
from fgtip import __version__
from fgtip.report import format_table
from fgtip.session.execute import execute
from fgtip.session.interrupts import Interrupts
from fgtip.session.report import EXIT_BAD_INPUT, EXIT_FAILED
from fgtip.session.resume import ARGS_FILE, read_recorded
from fgtip.session.runner import SessionSettings
from fgtip.session.trial_dir import SessionDirectory
from scenes.objects import PAPER

PROG = "fgtip.session"
# In front of the robot where both cameras see the object whole and the arm reaches both edges
DEFAULT_POSE = {"monitor": "0.50,0,0"}


def parser():
    ap = OneLineParser(prog=f"python -m {PROG}", description=__doc__.split("\n\n")[1])
    ap.add_argument("--driver", default="sim", choices=("sim", "hardware"),
                    help="sim (the pybullet cell, default) or hardware (the cell of --cell)")
    ap.add_argument("--cell", metavar="CELL.toml", help="hardware: the cell file (drivers/cells/)")
    ap.add_argument("--dry-run", action="store_true", help="hardware: connect, check, perceive and plan; no motion")
    ap.add_argument("--yes", action="store_true", help="hardware: move without asking")
    ap.add_argument("--object", help=f"sim: {', '.join(PAPER)} or a single-body .urdf (default box); "
                    "hardware: the object's name for the report")
    ap.add_argument("--pose", metavar="X,Y,YAW", help="the object's frame {P} in {B}: x, y [m], yaw [rad] "
                    "(default 0.45,0,0; the monitor 0.50,0,0)")
    ap.add_argument("--trials", type=int, default=1, help="press-and-pull trials, a return to rest between them (default 1)")
    ap.add_argument("--seed", type=int, default=0, help="sensor-noise and planner seed (default 0)")
    ap.add_argument("--pivots", type=int, choices=(1, 2), help="1: the near edge only; 2: both (default: 2 when the "
                    "far edge is reachable and its width seen)")
    ap.add_argument("--x-c", metavar="MEAN[,SD]", help="a prior on x_c [m] from the near edge, instead of vision's")
    ap.add_argument("--noise", choices=("on", "off"), default="on", help="sensor noise in the sim (default on)")
    ap.add_argument("--out", metavar="DIR", help="output directory, new or empty (default runs/OBJECT-TIME)")
    ap.add_argument("--policy", choices=("planner", "paper"), default="planner",
                    help="the press: planner (chance-constrained, default) or paper (5 N x1.25 after each failed "
                    "attempt, at the press point nearest the edge, within the same force limits)")
    ap.add_argument("--zc-sd-stop", type=float, metavar="SD", help="end an arc once the live SD of z_c [m] is under SD")
    ap.add_argument("--viewer", action="store_true", help="also stream the recording to a rerun viewer")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    ap.add_argument("--resume", metavar="DIR", help="continue the session that stopped in DIR (interrupted, killed or "
                    "failed): its trials are kept, the object is checked against the recorded one, the rest is run; "
                    "its own options, any given here over them")
    return ap


def settings_from(a) -> SessionSettings:
    from dataclasses import replace
    if a.trials < 1:
        raise UsageError(f"--trials: expected a positive number, got {a.trials}")
    if a.seed < 0:
        raise UsageError(f"--seed: expected a number >= 0, got {a.seed}")
    if a.zc_sd_stop is not None and not a.zc_sd_stop > 0:
        raise UsageError(f"--zc-sd-stop: expected a positive SD in metres, got {a.zc_sd_stop}")
    s = SessionSettings(trials=a.trials, pivots=a.pivots, x_c=mean_sd("--x-c", a.x_c), seed=a.seed,
                        policy=a.policy)
    if a.zc_sd_stop:
        s = replace(s, attempt=replace(s.attempt, zc_sd_stop_m=a.zc_sd_stop))
    return s


def open_rig(a):
    if a.driver == "hardware":
        return open_hardware(a)
    if a.cell or a.dry_run:
        raise UsageError("--cell and --dry-run are for --driver hardware")
    pose = parse_pose(a.pose or DEFAULT_POSE.get(a.object, "0.45,0,0"))
    with quiet_native_stderr():  # pybullet prints its build time on import
        from fgtip.session.sim_rig import SimRig
        return SimRig(a.object, pose, seed=a.seed, noise=a.noise == "on")


def open_hardware(a):
    """The cell file checked, then everything connected (nothing moves yet)."""
    from fgtip.session.hardware_rig import HardwareRig  # here: the sim needs none of the real drivers
    if not a.cell:
        raise UsageError("--driver hardware needs --cell CELL.toml")
    if a.pose:
        raise UsageError("--pose is the sim's: on a cell the cameras find the object")
    cell = load_cell(a.cell)
    return HardwareRig(cell)


def _without(argv: list[str], option: str) -> list[str]:
    """argv without option and its value (either form: `--out DIR`, `--out=DIR`)."""
    out, skip = [], False
    for x in argv:
        if skip:
            skip = False
        elif x == option:
            skip = True
        elif not x.startswith(option + "="):
            out.append(x)
    return out


def _free_name(out: SessionDirectory, stem: str, ext: str) -> str:
    n, name = 1, stem + ext
    while os.path.exists(out.file(name)):
        n += 1
        name = f"{stem}_{n}{ext}"
    return name


def confirm(rig, a) -> bool:
    if a.yes:
        return True
    print(f"{PROG}: the arm will move (cell {rig.cell.path}, force limit {rig.cell.limits.force_N:.0f} N, speed limit "
          f"{rig.cell.limits.speed_m_s:.2f} m/s). Keep the emergency stop at hand. Move? [y/N] ", end="", flush=True)
    try:
        return input().strip().lower() in ("y", "yes")
    except EOFError:
        return False


def main(argv: list[str] | None = None, own_process: bool = False) -> int:
    with Interrupts(PROG, own_process) as interrupts:
        try:
            code = _main(argv, interrupts)
        except Interrupted as e:  # before the session began (connecting, the prompt): nothing recorded
            print(f"{PROG}: {e} before the session began; nothing was recorded", file=sys.stderr)
            return e.exit_code
    return interrupts.first.exit_code if interrupts.first is not None else code


def _main(argv: list[str] | None, interrupts: Interrupts) -> int:
    t0 = time.perf_counter()
    try:
        argv = sys.argv[1:] if argv is None else list(argv)
        a = parser().parse_args(argv)
        resume = None
        if a.resume:  # the stopped session's own options, those given now over them
            resume = read_recorded(a.resume)
            a = parser().parse_args(resume.argv + _without(argv, "--resume"))
            a.out = a.resume = resume.path
        s = settings_from(a)
        a.object = a.object or ("box" if a.driver == "sim" else "object")
        name = os.path.splitext(os.path.basename(a.object))[0]
        try:
            rig = open_rig(a)  # a bad object or pose fails here, before any directory is made
        except FgtipError as e:
            if a.driver == "hardware" and not isinstance(e, (UsageError, CellError)):
                print(f"{PROG}: {e}", file=sys.stderr)  # the cell did not answer: not the input's fault
                return EXIT_FAILED
            raise
        try:
            if a.driver == "hardware" and a.dry_run:
                from fgtip.session.dry_run import dry_run
                try:
                    return dry_run(rig, s, print)
                finally:
                    rig.close()
            if resume is not None:
                out = SessionDirectory.reopen(resume.path)
            else:
                out = SessionDirectory(a.out or os.path.join("runs", f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"))
                write_json(out.file(ARGS_FILE), {"argv": _without(argv, "--out"), "fgtip_version": __version__})
            if a.driver == "hardware":
                if not confirm(rig, a):
                    rig.close()
                    print(f"{PROG}: not confirmed; nothing moved", file=sys.stderr)
                    return EXIT_BAD_INPUT
                try:
                    rig.identify_tool_weight()
                except FgtipError as e:
                    rig.close()
                    print(f"{PROG}: tool identification: {e}", file=sys.stderr)
                    return EXIT_FAILED
        except BaseException:  # a bad --out, Ctrl-C at the prompt: the drivers close (the arm stops)
            rig.close()
            raise
    except FgtipError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    say = (lambda phase, text: None) if a.quiet else (
        lambda phase, text: print(f"[{time.perf_counter() - t0:6.1f} s] {phase:<8} {text}", flush=True))
    try:
        rep, _ = execute(rig, out, s, progress=say, viewer=a.viewer, quiet_native=quiet_native_stderr,
                         extra=({"object_pose": list(parse_pose(a.pose or DEFAULT_POSE.get(a.object, "0.45,0,0"))),
                                 "noise": a.noise == "on"} if a.driver == "sim" else {"cell": os.path.abspath(a.cell)}),
                         interrupts=interrupts, resume=resume,
                         recording_name=_free_name(out, "recording_resumed", ".rrd") if resume else "recording.rrd")
    except FgtipError as e:  # the object not in view at that pose, a recording that cannot be written
        print(f"{PROG}: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        rig.close()
    ss = rep["session"]
    if ss["status"] == SessionStatus.INTERRUPTED:
        print(f"{PROG}: {ss['why'][0]}; {ss['trials_complete']}/{ss['trials_requested']} trials complete; "
              f"report {out.file('report.json')}", file=sys.stderr)
        return ss["exit_code"]
    if not a.quiet:
        print(format_table(rep))
        print(f"  session: {ss['status']} (exit {ss['exit_code']}), {ss['trials_complete']}/{ss['trials_requested']} trials, "
              f"{ss['pivots']} pivot(s), {ss['wall_s']:.0f} s" + "".join(f"\n  {w}" for w in ss["why"]))
        if rig.robot.fault_retreat():
            print(f"  arm: {rig.robot.fault_retreat()}")
        print(f"  report: {out.file('report.html')}")
    return rep["session"]["exit_code"]


if __name__ == "__main__":
    sys.exit(main(own_process=True))
