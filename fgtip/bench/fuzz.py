"""Every parser against hostile input: random and mutated bytes, truncated gzip, NaN / inf / huge
values in each column, duplicated or reversed timestamps, streams of mismatched lengths, wrong
types in JSON and TOML, out-of-range message fields. Each case must end in the parser's result
or its one-line typed error (an FgtipError naming the file or the message) - never another
exception, a hang (HANG_S) or running out of memory.

    python -m fgtip.bench fuzz [--cases N] [--seed S] [--json FILE]

The cases come from hypothesis (a test dependency: `pip install -e .[test]`), generation only,
with a fixed seed and budget; tests/test_fuzz.py runs the same targets with a small budget, where
hypothesis shrinks a failure to its smallest case."""
from __future__ import annotations

import gzip
import json
import math
import os
import re
import resource
import signal
import tempfile
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from core.errors import FgtipError

HANG_S = 10.0  # one case longer than this is a hang
VALUE_TOKENS = ["nan", "inf", "-inf", "NaN", "1e308", "-1e308", "1e400", "1e15", "", "x", "0x10", "1,2", " ", "--1",
                "9" * 400]


@dataclass(frozen=True)
class Target:
    """One parser under fuzzing.

    name: how reports call it.
    strategy: () -> a hypothesis strategy of cases (built on demand: hypothesis loads then).
    call: (case, workdir) -> the parser's result; raises its typed error on bad input.
    names: (case, workdir) -> a regex the error message must match (the file or message named).
    valid: what an accepted result must satisfy: (result) -> "" or what is wrong.
    weight: share of the budget (the directory target, which estimates, is slower).
    """
    name: str
    strategy: Callable
    call: Callable
    names: Callable
    valid: Callable = lambda r: ""
    weight: float = 1.0


# ---- cases --------------------------------------------------------------------------------------
def _st():
    from hypothesis import strategies as st
    return st


def mutations(data, buf: bytes, max_ops: int = 6) -> bytes:
    """buf with a few byte edits drawn from data: flips, cuts, inserts, duplicated and deleted
    chunks."""
    st = _st()
    b = bytearray(buf)
    for _ in range(data.draw(st.integers(1, max_ops))):
        if not b:
            break
        i = data.draw(st.integers(0, len(b) - 1))
        op = data.draw(st.sampled_from(["flip", "cut", "insert", "dup", "delete"]))
        if op == "flip":
            b[i] ^= data.draw(st.integers(1, 255))
        elif op == "cut":
            del b[i:]
        elif op == "insert":
            b[i:i] = data.draw(st.binary(min_size=1, max_size=8))
        elif op == "dup":
            n = data.draw(st.integers(1, 64))
            b[i:i] = b[i:i + n]
        else:
            del b[i:i + data.draw(st.integers(1, 64))]
    return bytes(b)


def csv_edits(data, text: str, max_ops: int = 4) -> str:
    """A CSV's rows edited: a field replaced by a hostile value, a row duplicated, two swapped,
    the data reversed, a field dropped, the header changed, the text cut anywhere."""
    st = _st()
    lines = text.split("\n")
    for _ in range(data.draw(st.integers(1, max_ops))):
        if len(lines) < 2:
            break
        op = data.draw(st.sampled_from(["value", "dup", "swap", "reverse", "drop_field", "header", "cut"]))
        i = data.draw(st.integers(1, max(1, len(lines) - 2)))
        if op == "value":
            f = lines[i].split(",")
            f[data.draw(st.integers(0, len(f) - 1))] = data.draw(st.sampled_from(VALUE_TOKENS))
            lines[i] = ",".join(f)
        elif op == "dup":
            lines.insert(i, lines[i])
        elif op == "swap":
            j = data.draw(st.integers(1, max(1, len(lines) - 2)))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "reverse":
            lines[1:-1] = lines[1:-1][::-1]
        elif op == "drop_field":
            lines[i] = ",".join(lines[i].split(",")[:-1])
        elif op == "header":
            lines[0] = data.draw(st.sampled_from(["", "t_s,fx", "t,fx,fy,fz,tx,ty,tz", lines[0] + ",extra",
                                                  lines[0].upper(), "\ufefft_s" + lines[0][3:]]))
        else:
            t = "\n".join(lines)
            lines = t[:data.draw(st.integers(0, len(t)))].split("\n")
    return "\n".join(lines)


# ---- the valid inputs the mutations start from ---------------------------------------------------
_VALID: dict = {}


def valid_directory() -> str:
    """A small trial directory of the synthetic generator (one trial over each edge and a push,
    every 8th row): the text of each file, by name."""
    if "dir" not in _VALID:
        from fgtip.synth.dataset import synthesize, write_dataset
        from fgtip.synth.generator import TrialSpec
        from fgtip.synth.objects import OBJECTS
        ds = synthesize(OBJECTS["box"], n_trials=2, seed=0, spec=TrialSpec(speed=0.01), x_c_prior_sd=None,
                        width_sd=5e-4, edges=("near", "far"))
        with tempfile.TemporaryDirectory() as d:
            write_dataset(ds, d, gz=False)
            files = {}
            for name in sorted(os.listdir(d)):
                with open(os.path.join(d, name)) as f:
                    text = f.read()
                if name.endswith(".csv"):
                    lines = text.split("\n")
                    text = "\n".join([lines[0], *lines[1:-1][::8]]) + "\n"
                files[name] = text
        _VALID["dir"] = files
    return _VALID["dir"]


def valid_cell_text() -> str:
    import drivers
    with open(os.path.join(os.path.dirname(drivers.__file__), "cells", "emulated.toml")) as f:
        return f.read()


# ---- targets ------------------------------------------------------------------------------------
def _write(workdir: str, name: str, data: bytes | str) -> str:
    path = os.path.join(workdir, name)
    with open(path, "wb") as f:
        f.write(data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data)
    return path


def _fresh_dir(workdir: str, name: str, files: dict) -> str:
    """workdir/name holding exactly files (name -> text)."""
    d = os.path.join(workdir, name)
    os.makedirs(d, exist_ok=True)
    for old in os.listdir(d):
        os.remove(os.path.join(d, old))
    for f, text in files.items():
        _write(d, f, text)
    return d


def _stream_ok(result) -> str:
    stream = result[0]
    if not np.all(np.isfinite(stream.t)) or (np.diff(stream.t) <= 0).any():
        return "accepted a stream whose time is not finite and increasing"
    values = stream.wrench if hasattr(stream, "wrench") else stream.base_t_tip
    if not np.all(np.isfinite(values)):
        return "accepted non-finite values"
    return "" if np.max(np.abs(values), initial=0.0) <= 1e12 else "accepted a value beyond 1e12"


def _file_named(name: str):
    return lambda case, workdir: re.escape(name)


def _read_ft_bytes(case, workdir):
    from core.trial.reader import read_ft
    return read_ft(_write(workdir, "trial_01_ft.csv", case))


def _read_ft_text(case, workdir):
    return _read_ft_bytes(case, workdir)


def _read_pose_text(case, workdir):
    from core.trial.reader import read_pose
    from core.trial.records import TRIAL_STATES
    return read_pose(_write(workdir, "trial_01_pose.csv", case), TRIAL_STATES)


def _read_gz(case, workdir):
    from core.trial.reader import read_ft
    return read_ft(_write(workdir, "trial_01_ft.csv.gz", case))


def _columns_case():
    st = _st()
    hostile = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([1e308, -1e308, 1e15, 5e-324, 0.0])

    @st.composite
    def case(draw):
        n = draw(st.integers(1, 40))
        t = list(np.cumsum(draw(st.lists(st.floats(-0.01, 0.02), min_size=n, max_size=n))))
        order = draw(st.sampled_from(["as drawn", "reversed", "duplicated", "sorted"]))
        if order == "reversed":
            t = t[::-1]
        elif order == "duplicated":
            t = t[: n // 2 + 1] + t[n // 2:]
        elif order == "sorted":
            t = sorted(t)
        rows = []
        for ti in t:
            row = [ti, *draw(st.lists(hostile | st.floats(-1, 1), min_size=3, max_size=3))]
            q = draw(st.sampled_from([[0, 0, 0, 1], [0, 0.7071067811865476, 0, 0.7071067811865476]]))
            if draw(st.integers(0, 9)) == 0:
                q = draw(st.lists(hostile, min_size=4, max_size=4))
            rows.append(row + list(q) + [draw(st.sampled_from([1, 2, 3, 4, 5, 6, 0, -1, 3.5]))])
        return "t_s,x,y,z,qx,qy,qz,qw,state\n" + "".join(",".join(repr(float(v)) for v in r) + "\n" for r in rows)
    return case()


def _meta_case():
    st = _st()
    leaves = (st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=6)
              | st.sampled_from(["fgtip.trial/1", 1e400, -1.0, 0.0]))
    tree = st.recursive(leaves, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner,
                                                                                            max_size=4), max_leaves=12)

    @st.composite
    def case(draw):
        d = json.loads(valid_directory()["meta.json"])
        if draw(st.booleans()):  # a field of the valid meta replaced by a value of any type
            for _ in range(draw(st.integers(1, 3))):
                node, key = d, draw(st.sampled_from(sorted(d)))
                while isinstance(node[key], dict) and node[key] and draw(st.booleans()):
                    node, key = node[key], draw(st.sampled_from(sorted(node[key])))
                node[key] = draw(tree)
            return json.dumps(d, allow_nan=True).encode()
        return mutations(draw(st.data()), json.dumps(d).encode())
    return case()


def _read_meta(case, workdir):
    from core.trial.reader import load_json, parse_meta
    path = _write(workdir, "meta.json", case)
    return parse_meta(path, load_json(path))


def _overrides_case():
    st = _st()
    values = (st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=6)
              | st.lists(st.floats() | st.integers(), max_size=4)
              | st.dictionaries(st.sampled_from(["point", "axis", "sd_m", "press_N", "outcome"]),
                                st.floats() | st.text(max_size=4) | st.lists(st.floats(), max_size=4), max_size=3))
    keys = st.sampled_from(["pivot", "edge", "group", "press_attempts", "x_c", "width"]) | st.text(max_size=6)
    return st.dictionaries(keys, values | st.lists(values, max_size=3), max_size=4)


def _apply_overrides(case, workdir):
    from core.trial.reader import apply_overrides, load_json, parse_meta
    meta = parse_meta("meta.json", json.loads(valid_directory()["meta.json"]))
    path = _write(workdir, "trial_01_meta.json", json.dumps(case, allow_nan=True))
    return apply_overrides(path, meta, load_json(path))


def _shift_time(row: str, dt: float) -> str:
    """A CSV row with its time moved by dt; a row an earlier mutation broke stays broken."""
    t, *rest = row.split(",")
    try:
        return ",".join([repr(float(t) + dt), *rest])
    except ValueError:
        return row


def _directory_case():
    st = _st()

    @st.composite
    def case(draw):
        files = dict(valid_directory())
        for _ in range(draw(st.integers(1, 2))):
            name = draw(st.sampled_from(sorted(files)))
            op = draw(st.sampled_from(["shorten", "shift", "edit", "bytes", "remove"]))
            text = files[name]
            if op == "remove":
                del files[name]
            elif op in ("shorten", "shift") and name.endswith(".csv"):  # mismatched streams
                lines = text.rstrip("\n").split("\n")
                if op == "shorten":
                    keep = draw(st.integers(0, len(lines) - 1))
                    lo = draw(st.integers(0, len(lines) - 1 - keep))
                    lines = [lines[0], *lines[1 + lo:1 + lo + keep]]
                else:
                    dt = draw(st.sampled_from([-100.0, -1.0, 0.5, 3.0, 1e6]))
                    lines = [lines[0]] + [_shift_time(r, dt) for r in lines[1:]]
                files[name] = "\n".join(lines) + "\n"
            elif op == "edit" and name.endswith(".csv"):
                files[name] = csv_edits(draw(st.data()), text)
            else:
                files[name] = mutations(draw(st.data()), text.encode()).decode("utf-8", "replace")
        return files
    return case()


def _estimate_directory(case, workdir):
    from core.trial.reader import read_trial_set
    from fgtip.estimator import estimate
    d = _fresh_dir(workdir, "dir", case)
    return estimate(read_trial_set(d), per_trial=False)


def _estimate_ok(res) -> str:
    if res.fused is None:
        return ""
    for k in ("m", "z_c", "mu_t"):
        e = res.fused.estimate(k) if k in res.fused.names else None
        if e is not None and e.mean is not None and not (math.isfinite(e.mean) and math.isfinite(e.sd)):
            return f"estimated a non-finite {k}: {e.mean} +/- {e.sd}"
    return ""


def _cell_case():
    st = _st()

    @st.composite
    def case(draw):
        text = valid_cell_text()
        if draw(st.booleans()):
            return mutations(draw(st.data()), text.encode()).decode("utf-8", "replace")
        lines = text.split("\n")
        for _ in range(draw(st.integers(1, 3))):
            i = draw(st.integers(0, len(lines) - 1))
            if "=" in lines[i]:
                lines[i] = lines[i].split("=")[0] + "= " + draw(st.sampled_from(
                    ["0", "-1", "1e400", "nan", "inf", '"x"', "true", "[]", "[1, 2]", "{}", "1979-05-27", "65536",
                     '"tcp://h:1"', "[[0, 0, 0, 1]]", "-1e308", '""']))
            else:
                lines[i] = draw(st.sampled_from(["[robot]", "[[camera]]", "[x]", "", "= =", '"']))
        return "\n".join(lines)
    return case()


def _load_cell(case, workdir):
    from drivers.cell import load_cell
    return load_cell(_write(workdir, "cell.toml", case))


def _egm_case():
    st = _st()

    @st.composite
    def case(draw):
        kind = draw(st.sampled_from(["robot", "sensor"]))
        if draw(st.booleans()):
            return kind, draw(st.binary(max_size=300))
        q = draw(st.lists(st.floats(allow_nan=True, allow_infinity=True) | st.floats(-3, 3), min_size=6, max_size=6))
        with np.errstate(all="ignore"):  # degrees of a huge angle: inf, which the parser must refuse
            buf = _pack_egm(kind, draw, q)
        return kind, mutations(draw(st.data()), buf) if draw(st.booleans()) else buf
    return case()


def _pack_egm(kind, draw, q):
    st = _st()
    from drivers.irb120 import egm
    seq = draw(st.integers(0, 2 ** 32 - 1))
    if kind == "robot":
        return egm.pack_robot(egm.RobotFeedback(seq, draw(st.integers(0, 2 ** 32 - 1)), np.array(q), True, True, True))
    return egm.pack_sensor(egm.SensorTarget(seq, np.array(q)))


def _parse_egm(case, workdir):
    from drivers.irb120 import egm
    kind, buf = case
    return (egm.parse_robot if kind == "robot" else egm.parse_sensor)(buf)


def _egm_ok(r) -> str:
    return "" if r.q.shape == (6,) and np.all(np.isfinite(r.q)) else "accepted joints that are not 6 finite angles"


def _rdt_case():
    st = _st()
    from drivers.netft import rdt

    @st.composite
    def case(draw):
        kind = draw(st.sampled_from(["records", "request"]))
        if draw(st.booleans()):
            return kind, draw(st.binary(max_size=200))
        if kind == "request":
            buf = rdt.request(draw(st.sampled_from(sorted(rdt.COMMANDS))), draw(st.integers(0, 2 ** 32 - 1)))
        else:
            recs = [rdt.RdtRecord(draw(st.integers(0, 2 ** 32 - 1)), draw(st.integers(0, 2 ** 32 - 1)),
                                  draw(st.integers(0, 2 ** 32 - 1)),
                                  np.array(draw(st.lists(st.integers(-2 ** 31, 2 ** 31 - 1), min_size=6, max_size=6))))
                    for _ in range(draw(st.integers(1, 4)))]
            buf = b"".join(rdt.pack_record(r) for r in recs)
        return kind, mutations(draw(st.data()), buf) if draw(st.booleans()) else buf
    return case()


def _parse_rdt(case, workdir):
    from drivers.netft import rdt
    kind, buf = case
    return rdt.parse_records(buf) if kind == "records" else rdt.parse_request(buf)


def _xml_case():
    st = _st()
    from drivers.netft.calibration import Calibration, netftapi2_xml

    @st.composite
    def case(draw):
        text = netftapi2_xml(Calibration(1000000.0, 1000000.0, "N", "Nm", (65.0, 65.0, 200.0), (5.0, 5.0, 5.0), 500.0))
        if draw(st.booleans()):
            return mutations(draw(st.data()), text.encode())
        tag = draw(st.sampled_from(["cfgcpf", "cfgcpt", "scfgfu", "scfgtu", "cfgmr", "comrdtrate", "cfgfu"]))
        value = draw(st.sampled_from(VALUE_TOKENS + ["0", "-5", "lbf", "1e-400", "<x/>", "&amp;", "]]>"]))
        return re.sub(f"<{tag}>[^<]*</{tag}>", f"<{tag}>{value}</{tag}>", text).encode()
    return case()


def _parse_xml(case, workdir):
    from drivers.netft.calibration import parse_netftapi2
    return parse_netftapi2(case)


def _frame_case():
    st = _st()
    from drivers.realsense import Intrinsics
    from drivers.realsense.frames import HEADER, DepthFrame, encode_frame

    @st.composite
    def case(draw):
        if draw(st.integers(0, 3)) == 0:
            return draw(st.binary(max_size=400))
        w, h = draw(st.integers(1, 8)), draw(st.integers(1, 6))
        intr = Intrinsics(w, h, 5.5, 5.25, 2.5, 1.5, "inverse_brown_conrady", (0.1, -0.2, 0.001, 0.002, 0.03))
        buf = bytearray(encode_frame(DepthFrame(12.3, np.zeros((h, w), np.uint16), 1e-3, intr, "cam-1")))
        if draw(st.booleans()):  # a header field out of range: sizes, payload, scale, intrinsics
            fields = list(HEADER.unpack(bytes(buf[:HEADER.size])))
            i = draw(st.integers(1, len(fields) - 1))
            v = fields[i]
            if isinstance(v, bytes):
                fields[i] = draw(st.binary(min_size=len(v), max_size=len(v)))
            elif isinstance(v, float):
                fields[i] = draw(st.sampled_from([math.nan, math.inf, -1.0, 0.0, 1e308]))
            else:
                fields[i] = draw(st.sampled_from([0, 1, 2 ** 16 - 1, 2 ** 32 - 1, 255, 4096]))
            try:
                buf[:HEADER.size] = HEADER.pack(*fields)
            except Exception:  # a value the field cannot hold: the original header
                pass
        return mutations(draw(st.data()), bytes(buf)) if draw(st.booleans()) else bytes(buf)
    return case()


def _decode_frame(case, workdir):
    from drivers.realsense.frames import decode_frame
    return decode_frame(case)


def _frame_ok(f) -> str:
    return "" if f.depth.shape == (f.intrinsics.height, f.intrinsics.width) else "depth shape does not match the size"


SESSION_LOG = [
    {"t_wall": 1.0, "phase": "perceive", "why": "at rest", "pivot": [0.4, 0.0, 0.0], "axis": [0.0, 1.0, 0.0],
     "width": 0.1, "top_height": 0.2, "x_c_prior": [0.05, 0.029], "notes": []},
    {"t_wall": 2.0, "phase": "mode1", "result": "slid", "peak_N": 1.2, "detail": "", "f_t": 1.03},
    {"t_wall": 3.0, "phase": "pivots", "n": 2, "why": "the far edge is reachable"},
    {"t_wall": 4.0, "phase": "perceive", "why": "after the push", "pivot": [0.401, 0.0, 0.0], "axis": [0.0, 1.0, 0.0],
     "width": 0.1, "top_height": 0.2, "x_c_prior": [0.05, 0.029], "notes": []}]


def _resume_case():
    st = _st()
    values = st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5) | st.lists(st.floats(), max_size=4)

    @st.composite
    def case(draw):
        log = [dict(x) for x in SESSION_LOG]
        args = {"argv": ["--object", "box", "--quiet"], "fgtip_version": "0"}
        if draw(st.booleans()):  # a logged field of any type
            x = log[draw(st.integers(0, len(log) - 1))]
            x[draw(st.sampled_from(sorted(x)))] = draw(values)
        if draw(st.integers(0, 3)) == 0:
            args["argv"] = draw(values | st.lists(values, max_size=3) | st.just(["--resume", "x"]))
        text = "".join(json.dumps(x, allow_nan=True) + "\n" for x in log)
        if draw(st.integers(0, 3)) == 0:
            text = mutations(draw(st.data()), text.encode()).decode("utf-8", "replace")
        return {"session.jsonl": text, "session_args.json": json.dumps(args, allow_nan=True)}
    return case()


def _read_recorded(case, workdir):
    from types import SimpleNamespace

    from fgtip.session.resume import differs, read_recorded
    d = _fresh_dir(workdir, "stopped", {"meta.json": valid_directory()["meta.json"], **case})
    rec = read_recorded(d)
    rest = SimpleNamespace(pivot_point=np.array([0.4, 0.0, 0.0]), pivot_axis=np.array([0.0, 1.0, 0.0]), width=0.1,
                           top_height=0.2)
    return differs(rec, rest)


def _bytes():
    return _st().binary(max_size=600)


def _mutated_text(name: str):
    def make():
        st = _st()

        @st.composite
        def case(draw):
            text = valid_directory()[name]
            return csv_edits(draw(st.data()), text) if draw(st.booleans()) else \
                mutations(draw(st.data()), text.encode()).decode("utf-8", "replace")
        return case()
    return make


def _gz_case():
    st = _st()

    @st.composite
    def case(draw):
        raw = gzip.compress(valid_directory()["trial_01_ft.csv"].encode(), compresslevel=6)
        op = draw(st.sampled_from(["truncate", "mutate", "concatenated", "empty member"]))
        if op == "truncate":
            return raw[:draw(st.integers(0, len(raw) - 1))]
        if op == "concatenated":  # a second member, cut: how a journal in gz members would break
            extra = gzip.compress(b"0.5,1,2,3,4,5,6\n")
            return raw + extra[:draw(st.integers(0, len(extra)))]
        if op == "empty member":
            return gzip.compress(b"")
        return mutations(draw(st.data()), raw)
    return case()


TARGETS = [
    Target("trial CSV, random bytes", _bytes, _read_ft_bytes, _file_named("trial_01_ft.csv"), _stream_ok),
    Target("trial F/T CSV, mutated", _mutated_text("trial_01_ft.csv"), _read_ft_text,
           _file_named("trial_01_ft.csv"), _stream_ok),
    Target("trial pose CSV, mutated", _mutated_text("trial_01_pose.csv"), _read_pose_text,
           _file_named("trial_01_pose.csv"), _stream_ok),
    Target("trial pose CSV, hostile values and timestamps", _columns_case, _read_pose_text,
           _file_named("trial_01_pose.csv"), _stream_ok),
    Target("trial CSV, damaged gzip", _gz_case, _read_gz, _file_named("trial_01_ft.csv.gz"), _stream_ok),
    Target("meta.json", _meta_case, _read_meta, _file_named("meta.json")),
    Target("trial_XX_meta.json", _overrides_case, _apply_overrides, _file_named("trial_01_meta.json")),
    Target("trial directory, estimated", _directory_case, _estimate_directory,
           lambda case, workdir: re.escape(os.path.join(workdir, "dir")) + "|no Mode 1|trial", _estimate_ok, 0.25),
    Target("cell.toml", _cell_case, _load_cell, _file_named("cell.toml")),
    Target("a stopped session's records (--resume)", _resume_case, _read_recorded,
           lambda case, workdir: r"session\.jsonl|session_args\.json|meta\.json", lambda r: "" if isinstance(r, str) else
           "differs() did not answer in words"),
    Target("EGM messages", _egm_case, _parse_egm, lambda case, workdir: r"EGM|EgmRobot|EgmSensor", _egm_ok),
    Target("RDT messages", _rdt_case, _parse_rdt, lambda case, workdir: r"rdt"),
    Target("Net F/T netftapi2.xml", _xml_case, _parse_xml, lambda case, workdir: r"netftapi2\.xml|netft calibration"),
    Target("camera frame protocol", _frame_case, _decode_frame, lambda case, workdir: r"depth frame|camera", _frame_ok),
]


# ---- running ------------------------------------------------------------------------------------
class _Hang(BaseException):
    pass


def _alarm(signum, frame):
    raise _Hang


def check(target: Target, case, workdir: str) -> str:
    """"" when the case ended as it must (a sound result or the one-line typed error); else what
    went wrong."""
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, HANG_S)
    try:
        result = target.call(case, workdir)
    except FgtipError as e:
        msg = str(e)
        if "\n" in msg or not msg.strip():
            return f"{type(e).__name__} not on one line: {msg[:300]!r}"
        if not re.search(target.names(case, workdir), msg):
            return f"{type(e).__name__} does not name the file or message: {msg[:300]!r}"
        return ""
    except _Hang:
        return f"hang: more than {HANG_S:g} s"
    except MemoryError:
        return "out of memory"
    except Exception as e:
        where = traceback.extract_tb(e.__traceback__)[-1]
        return f"untyped {type(e).__name__} at {os.path.basename(where.filename)}:{where.lineno}: {str(e)[:200]}"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    return target.valid(result)


def fuzz_target(target: Target, cases: int, seed: int, workdir: str, on_failure=None) -> dict:
    """cases generated cases of target (hypothesis, generation only, seeded): counts and the first
    failures. on_failure(case, what): called on each (a test raises there to let hypothesis shrink)."""
    import warnings

    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as fixed_seed
    out = {"parser": target.name, "cases": 0, "failures": 0, "hangs": 0, "examples": [], "wall_s": 0.0}
    t0 = time.perf_counter()

    @fixed_seed(seed)
    @settings(max_examples=cases, deadline=None, database=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(target.strategy())
    def run(case):
        out["cases"] += 1
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # numpy's on hostile values: the outcome is what counts
            what = check(target, case, workdir)
        if what:
            out["failures"] += 1
            out["hangs"] += what.startswith("hang")
            if len(out["examples"]) < 5:
                out["examples"].append({"what": what, "case": repr(case)[:400]})
            if on_failure is not None:
                on_failure(case, what)
    run()
    out["wall_s"] = round(time.perf_counter() - t0, 2)
    return out


def run(*, cases: int = 12000, seed: int = 0) -> dict:
    total_w = sum(t.weight for t in TARGETS)
    parsers = []
    with tempfile.TemporaryDirectory() as workdir:
        for i, t in enumerate(TARGETS):
            parsers.append(fuzz_target(t, max(1, round(cases * t.weight / total_w)), seed + i, workdir))
    return {"cases": sum(p["cases"] for p in parsers), "failures": sum(p["failures"] for p in parsers),
            "hangs": sum(p["hangs"] for p in parsers), "seed": seed, "hang_s": HANG_S,
            "max_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1), "parsers": parsers}


def report(r: dict) -> str:
    lines = [f"Fuzzing every parser: {r['cases']} cases, {r['failures']} failures, {r['hangs']} hangs "
             f"(seed {r['seed']}, a hang: over {r['hang_s']:g} s; peak memory {r['max_rss_mb']:.0f} MB)",
             f"  {'parser':<48} {'cases':>7} {'failures':>9} {'hangs':>6} {'wall s':>7}"]
    for p in r["parsers"]:
        lines.append(f"  {p['parser']:<48} {p['cases']:>7} {p['failures']:>9} {p['hangs']:>6} {p['wall_s']:>7.1f}")
        for ex in p["examples"]:
            lines.append(f"      {ex['what']}  <- {ex['case'][:160]}")
    return "\n".join(lines)
