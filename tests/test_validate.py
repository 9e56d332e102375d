"""core.validate: one wording for every file fgtip reads (the cell file, a trial's JSON), and the
trial meta parser fuzzed as the cell file is: any JSON gives the object or one TrialFormatError."""
import copy
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.errors import TrialFormatError
from core.trial.reader import apply_overrides, parse_meta
from core.trial.records import SCHEMA
from core.validate import Fields
from drivers.cell import CellError, cell_from_dict

pytestmark = pytest.mark.unit

META = {"schema": SCHEMA, "gravity": 9.81, "fingertip_radius": 0.005,
        "tip_T_sensor": {"xyz": [0.0, 0.0, -0.05], "qxyzw": [0.0, 0.0, 0.0, 1.0]},
        "pivot": {"point": [0.5, 0.0, 0.0], "axis": [0.0, 1.0, 0.0], "sd_m": 0.001},
        "x_c": {"mean": 0.05, "sd": 0.001}, "width": {"mean": 0.1, "sd": 0.001},
        "tool": {"mass": 0.2, "com": [0.0, 0.0, 0.02], "skid_frac": [0.0, 0.5]}}


def _fields(d):
    return Fields("f.json", "sec.", d, TrialFormatError, "an object")


def test_each_reader_names_the_file_and_the_field():
    f = _fields({"a": "x", "b": -1.0, "c": [1, 2], "d": math.inf, "e": 3, "g": [0.3, 0.1]})
    cases = [(lambda: f.number("a"), "f.json: sec.a must be a number, not a string ('x')"),
             (lambda: f.positive("b"), "f.json: sec.b = -1 must be > 0"),
             (lambda: f.vector("c", 3), "f.json: sec.c must be an array of 3 numbers, not 2 entries"),
             (lambda: f.number("d"), "f.json: sec.d must be finite, not inf"),
             (lambda: f.one_of("e", ("near", "far")), "f.json: sec.e must be one of 'near', 'far', not 3"),
             (lambda: f.interval("g", 0.0, 1.0), "f.json: sec.g = [0.3, 0.1] must be [a, b] with 0 <= a <= b <= 1"),
             (lambda: f.number("z"), "f.json: missing sec.z"),
             (lambda: f.table("a"), "f.json: sec.a must be an object, not a string")]
    for call, message in cases:
        with pytest.raises(TrialFormatError) as e:
            call()
        assert str(e.value) == message


def test_defaults_and_nulls():
    f = _fields({"n": None, "x": 2})
    assert f.number("missing", 1.5) == 1.5 and f.number("n", None) is None and f.positive("x") == 2.0
    assert f.vector("missing", 3, None) is None and f.table("n", default=None) is None


def test_the_cell_file_and_a_trial_file_word_the_same_fault_alike():
    """A string where a positive number belongs: the same sentence after each file's field name."""
    import tomllib

    from tests.test_cell import EMULATED
    with open(EMULATED, "rb") as fh:
        cell = tomllib.load(fh)
    cell["limits"]["force_N"] = "x"
    with pytest.raises(CellError) as ce:
        cell_from_dict(cell, "cell.toml")
    meta = copy.deepcopy(META)
    meta["gravity"] = "x"
    with pytest.raises(TrialFormatError) as te:
        parse_meta("meta.json", meta)
    assert str(ce.value) == "cell.toml: [limits] force_N must be a number, not a string ('x')"
    assert str(te.value) == "meta.json: gravity must be a number, not a string ('x')"


def test_a_valid_meta_parses():
    m = parse_meta("meta.json", META)
    assert m.x_c.mean == 0.05 and m.skid_frac == (0.0, 0.5) and m.tool_mass == 0.2


_leaves = (st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8)
           | st.sampled_from([SCHEMA, "near", "far", "tipped"]))
_keys = st.sampled_from(sorted({*META, "point", "axis", "sd_m", "mean", "sd", "xyz", "qxyzw", "mass", "com",
                                "skid_frac", "pad_stiffness", "pad_compliance_m_per_N", "edge", "group",
                                "press_attempts", "press_N", "outcome", "push_base_q_tip", "object"})) | st.text(max_size=5)
_json = st.recursive(_leaves, lambda inner: st.lists(inner, max_size=5) | st.dictionaries(_keys, inner, max_size=6),
                     max_leaves=30)
FUZZ = settings(deadline=None, max_examples=300, suppress_health_check=[HealthCheck.too_slow])


def _set_path(d: dict, path: list, value) -> None:
    for k in path[:-1]:
        if not isinstance(d.get(k), dict):
            d[k] = {}
        d = d[k]
    d[path[-1]] = value


@FUZZ
@given(st.lists(st.tuples(st.lists(_keys, min_size=1, max_size=3), _json), min_size=1, max_size=4))
def test_fuzz_a_mutated_meta_gives_the_object_or_one_line(edits):
    meta = copy.deepcopy(META)
    for path, value in edits:
        _set_path(meta, path, value)
    for parse in (lambda: parse_meta("meta.json", meta),
                  lambda: apply_overrides("trial_01_meta.json", parse_meta("meta.json", META), meta)):
        try:
            parse()
        except TrialFormatError as e:
            assert "\n" not in str(e) and str(e).split(":")[0].endswith("meta.json"), str(e)
