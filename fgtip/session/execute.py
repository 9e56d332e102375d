"""Run a session on an open rig and write everything it produces into its directory: the trial
files as they arrive, then report.json, report.html and recording.rrd. Shared by the CLI, the
bench and the tests."""
from __future__ import annotations

import os
import time
from contextlib import nullcontext

from core.errors import FgtipError, Interrupted
from core.trial.writer import write_json
from fgtip.session.interrupts import Interrupts
from fgtip.session.report import session_report
from fgtip.session.report_html import render
from fgtip.session.resume import RecordedSession, ResumeError
from fgtip.session.rig import Rig
from fgtip.session.runner import Session, SessionRecord, SessionSettings
from fgtip.session.trial_dir import SessionDirectory


def execute(rig: Rig, out: SessionDirectory, s: SessionSettings = SessionSettings(), progress=None,
            record: bool = True, viewer: bool = False, quiet_native=nullcontext, extra: dict | None = None,
            interrupts: Interrupts | None = None, resume: RecordedSession | None = None,
            recording_name: str = "recording.rrd") -> tuple[dict, SessionRecord]:
    """The session, then its report (a fault ends the session early; the report says so). The
    rig stays open: the caller closes it. interrupts: the CLI's signal handlers - an interrupt
    (core.errors.Interrupted, from them or any other source) ends the session the way a fault
    does, the finger retreating first, and the report says "interrupted"; once the session's
    part is done, a signal no longer cuts the report short. resume: a stopped session of out's
    (fgtip.session.resume); an object that is not the recorded one raises ResumeError before
    anything recorded is touched."""
    t0 = time.perf_counter()
    recording = None
    if record:
        from fgtip.session.recording import SessionRecording
        recording = SessionRecording(out.file(recording_name))
        if viewer:
            try:
                recording.rec.spawn()
            except Exception:  # no viewer on a headless machine: the file still has it all
                pass
    session = Session(rig, out, s, progress=progress, recording=recording)
    try:
        with quiet_native():
            rec = session.run(resume)
    except ResumeError:  # refused before anything recorded was touched: no trace of this run either
        if recording:
            recording.close()
            recording = None
            os.remove(out.file(recording_name))
        raise
    except FgtipError as e:  # a fault outside an attempt (a move, a perception): keep what was recorded
        rec = session.rec
        if not rec.rests:  # the object was never seen: the pose or the scene is wrong, not the cell
            raise FgtipError(f"the cameras do not see the object whole: {e}") from None
        rec.fault = rec.fault or str(e)
    except Exception as e:  # a bug: the report still says what was recorded, and why it stopped
        rec = session.rec
        rec.fault = f"internal error: {type(e).__name__}: {e}"
    except Interrupted as e:
        rec = session.rec
        rec.interrupted = e
        progress = progress or (lambda phase, text: None)
        progress("stop", f"{e} during {rec.stopped_in}: retreating")
        rec.retreat = rig.robot.retreat(str(e))  # a second signal does not cut this short (Interrupts)
    finally:
        if interrupts is not None:
            interrupts.hold()
        if recording:
            recording.close()
    info = {**(extra or {}), **rig.report_extras()}  # the sim's truth: for comparison only
    rep, res, _ = session_report(rec, out.path, rig.driver, s, time.perf_counter() - t0, info)
    write_json(out.file("report.json"), rep)  # first: the page below is only its view
    tracks = {e.trial_index: e.results[-1].track for e in rec.edges if e.results and e.results[-1].track}
    try:
        page = render(rep, res, tracks)
    except Exception as e:  # a plot that cannot be drawn must not cost the report
        page = f"<!doctype html><p>report.html could not be drawn ({type(e).__name__}: {e}); see report.json</p>"
    with open(out.file("report.html"), "w") as f:
        f.write(page)
    return rep, rec
