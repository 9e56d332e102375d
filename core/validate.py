"""One validator for the files fgtip reads: the cell file (TOML) and the trial directory's JSON.

A `Fields` is one table of a file as parsed (a TOML section, a JSON object) with what the messages
call it; its readers return a field's value or raise the caller's error class with one line in one
wording for every file:

    FILE: PREFIX+KEY must be a number, not a string ('x')
    FILE: PREFIX+KEY = -1 must be > 0
    FILE: missing PREFIX+KEY

PREFIX is "[robot] " in a cell file and "pivot." in a trial's JSON. The message helpers never fail
on odd values (the parsers are fuzzed): numbers %g, strings quoted and cut short."""
from __future__ import annotations

import datetime
import difflib
import math
import os
import re
from dataclasses import dataclass

import numpy as np

MISSING = object()  # no default: the field is required


@dataclass(frozen=True)
class Fields:
    """One table of a file: file names it, prefix goes before each key in messages, items is the
    parsed table, error the exception class raised, table_word what the file format calls a table."""

    file: str
    prefix: str
    items: dict
    error_type: type[Exception]
    table_word: str = "a table"

    def error(self, key: str, what: str) -> Exception:
        return self.error_type(f"{self.file}: {self.prefix}{key} {what}")

    def kind(self, v) -> str:
        return self.table_word if isinstance(v, dict) else kind(v)

    def raw(self, key: str, default=MISSING):
        if key in self.items:
            return self.items[key]
        if default is MISSING:
            raise self.error_type(f"{self.file}: missing {self.prefix}{key}")
        return default

    def number_value(self, key: str, v) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(key, f"must be a number, not {self.kind(v)}{shown_suffix(v)}")
        try:
            x = float(v)
        except OverflowError:
            raise self.error(key, "is too large a number") from None
        if not math.isfinite(x):
            raise self.error(key, f"must be finite, not {x}")
        return x

    def number(self, key: str, default=MISSING) -> float | None:
        v = self.raw(key, default)
        if v is None and default is None:
            return None
        return self.number_value(key, v)

    def positive(self, key: str, default=MISSING) -> float | None:
        x = self.number(key, default)
        if x is not None and not x > 0:
            raise self.error(key, f"= {show(x)} must be > 0")
        return x

    def nonnegative(self, key: str, default=MISSING) -> float | None:
        x = self.number(key, default)
        if x is not None and not x >= 0:
            raise self.error(key, f"= {show(x)} must be >= 0")
        return x

    def integer(self, key: str, lo: int, hi: int, what: str = "an integer", default=MISSING) -> int:
        v = self.raw(key, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(key, f"must be {what}, not {self.kind(v)}{shown_suffix(v)}")
        if not lo <= v <= hi:
            raise self.error(key, f"= {show(v)} must be {what} in {lo}..{hi}")
        return v

    def string(self, key: str, allow_empty: bool = False, default=MISSING) -> str:
        v = self.raw(key, default)
        if not isinstance(v, str):
            raise self.error(key, f"must be a string, not {self.kind(v)}{shown_suffix(v)}")
        try:
            v.encode("utf-8")
        except UnicodeEncodeError:
            raise self.error(key, "is not valid text (a lone surrogate)") from None
        if not v and not allow_empty:
            raise self.error(key, "must not be empty")
        return v

    def one_of(self, key: str, choices: tuple, default=MISSING):
        v = self.raw(key, default)
        if isinstance(v, bool) or not isinstance(v, (str, int)) or v not in choices:
            raise self.error(key, f"must be one of {', '.join(map(show, choices))}, not {show(v)}")
        return v

    def vector(self, key: str, n: int, default=MISSING) -> np.ndarray | None:
        v = self.raw(key, default)
        if v is None and default is None:
            return None
        if not isinstance(v, (list, tuple)) or len(v) != n:
            got = entries(len(v)) if isinstance(v, (list, tuple)) else self.kind(v)
            raise self.error(key, f"must be an array of {n} numbers, not {got}")
        return np.array([self.number_value(f"{key}[{i}]", x) for i, x in enumerate(v)])

    def positive_vector(self, key: str, n: int) -> np.ndarray:
        x = self.vector(key, n)
        for i, xi in enumerate(x):
            if not xi > 0:
                raise self.error(f"{key}[{i}]", f"= {show(xi)} must be > 0")
        return x

    def interval(self, key: str, lo: float, hi: float, default=MISSING) -> tuple[float, float] | None:
        """[a, b] with lo <= a <= b <= hi."""
        x = self.vector(key, 2, default)
        if x is None:
            return None
        if not lo <= x[0] <= x[1] <= hi:
            bounds = f"{show(lo)} <= a <= b" + ("" if hi == math.inf else f" <= {show(hi)}")
            raise self.error(key, f"= [{show(float(x[0]))}, {show(float(x[1]))}] must be [a, b] with {bounds}")
        return float(x[0]), float(x[1])

    def table(self, key: str, default=MISSING) -> Fields | None:
        """The sub-table under key, named prefix+key. in messages."""
        v = self.raw(key, default)
        if v is None and default is None:
            return None
        if not isinstance(v, dict):
            raise self.error(key, f"must be {self.table_word}, not {self.kind(v)}")
        return Fields(self.file, f"{self.prefix}{key}.", v, self.error_type, self.table_word)

    def tables(self, key: str, default=MISSING) -> list[Fields]:
        """The array of tables under key, each named prefix+key[i]. in messages."""
        v = self.raw(key, default)
        if not isinstance(v, (list, tuple)):
            raise self.error(key, f"must be an array of {self.table_word.split(' ', 1)[1]}s, not {self.kind(v)}")
        out = []
        for i, x in enumerate(v):
            if not isinstance(x, dict):
                raise self.error(f"{key}[{i}]", f"must be {self.table_word}, not {self.kind(x)}")
            out.append(Fields(self.file, f"{self.prefix}{key}[{i}].", x, self.error_type, self.table_word))
        return out

    def no_unknown(self, known: tuple, what: str = "key") -> None:
        """Refuse a key not in known, with the closest known one as a hint."""
        for k in self.items:
            if k in known:
                continue
            close = difflib.get_close_matches(k if isinstance(k, str) else str(k), known, n=1)
            hint = f" (did you mean {close[0]}?)" if close else f" (known: {', '.join(known)})"
            raise self.error_type(f"{self.file}: unknown {what} {self.prefix}{key_text(k)}{hint}")


# ---- message helpers ---------------------------------------------------------------------------


def path_name(path) -> str:
    try:
        return os.fspath(path) if not isinstance(path, bytes) else os.fsdecode(path)
    except Exception:
        return repr(path)[:80]


def one_line(e: BaseException) -> str:
    return " ".join(str(e).split())[:300]


def kind(v) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, int):
        return "an integer"
    if isinstance(v, float):
        return "a float"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, (list, tuple)):
        return "an array"
    if isinstance(v, dict):
        return "a table"
    if isinstance(v, (datetime.date, datetime.time)):
        return "a date/time"
    if v is None:
        return "nothing (None)"
    return f"a {type(v).__name__}"


def show(v) -> str:
    """A value as the messages print it: numbers %g, strings quoted and cut short."""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, int):
        return str(v) if abs(v) < 10**18 else ("a huge integer" if v > 0 else "a huge negative integer")
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, str):
        r = repr(v)
        return r if len(r) <= 60 else r[:57] + "...'"
    return kind(v)


def entries(n: int) -> str:
    return "1 entry" if n == 1 else f"{n} entries"


def shown_suffix(v) -> str:
    if isinstance(v, float):
        return f" ({v!r})"  # 6510.0, where %g would hide the float
    return f" ({show(v)})" if isinstance(v, (str, int)) else ""


def key_text(k) -> str:
    if isinstance(k, str) and re.fullmatch(r"[A-Za-z0-9_-]{1,40}", k):
        return k
    return show(k) if isinstance(k, (str, int, float)) else repr(type(k).__name__)
