"""Field rules shared by the description constructors and the TOML/CSV readers.

The rules (type, finiteness, sign, array length and monotonicity) live here once.  Every
description class checks its own fields in ``__post_init__`` with a :class:`Check` named after
the object (``InputError("Structure", "mass", -100.0, "must be positive")``); the file readers
pass the raw values to the constructors and, through :meth:`Table.build`, re-label an error
with the file and the dotted field path (``vehicle.toml: field 'tanks[LOX].radius'``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, Iterable, Literal, NoReturn, overload

import numpy as np

from .._validate import BOUNDS, Bound, check_bound, check_count, is_real
from ..errors import InputError, TomlSyntaxError, UnknownKeyError, closest_key

__all__ = ["Check", "Table", "FrozenDict", "freeze", "read_only", "read_toml", "set_fields",
           "check_numbers",
           "ANY", "POSITIVE", "NONNEGATIVE", "OPTIONAL_POSITIVE", "OPTIONAL_NONNEGATIVE",
           "OPTIONAL", "rule", "BOUNDS"]

_MISSING = object()


def read_only(a) -> np.ndarray:
    """A read-only float copy of ``a`` (frozen descriptions hold no writable arrays)."""
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


class FrozenDict(dict):
    """A read-only ``dict`` (JSON-serialisable, compares as a dict); see :func:`freeze`."""

    def _read_only(self, *args, **kwargs):
        raise TypeError(f"{type(self).__name__} is read-only (build a new one instead)")

    __setitem__ = __delitem__ = __ior__ = _read_only
    clear = pop = popitem = setdefault = update = _read_only

    def __reduce__(self):
        return type(self), (dict(self),)

    def __repr__(self):
        return f"{type(self).__name__}({dict.__repr__(self)})"


def freeze(value: Any) -> Any:
    """A deep read-only copy: mappings become :class:`FrozenDict`, lists and tuples tuples."""
    if isinstance(value, Mapping):
        return FrozenDict({k: freeze(v) for k, v in value.items()})
    if isinstance(value, (list, tuple)):
        return tuple(freeze(v) for v in value)
    return value


_is_real = is_real


class Check:
    """Validators for the fields of one object; each returns the checked, coerced value.

    Parameters
    ----------
    source : str
        The object or file named in error messages, e.g. ``"Tank('LOX')"``.
    prefix : str, optional
        Dotted location prepended to field names, e.g. ``"tanks[LOX]"``.
    """

    def __init__(self, source: str, prefix: str = ""):
        self.source, self.prefix = source, prefix

    def _name(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def fail(self, key: str, value: Any, reason: str) -> NoReturn:
        """Raise the :class:`InputError` for field ``key``."""
        raise InputError(self.source, self._name(key), value, reason)

    @overload
    def string(self, key: str, v: Any, *, optional: Literal[False] = False) -> str: ...

    @overload
    def string(self, key: str, v: Any, *, optional: bool) -> str | None: ...

    def string(self, key: str, v: Any, *, optional: bool = False) -> str | None:
        if v is None and optional:
            return None
        if not isinstance(v, str):
            self.fail(key, v, "must be a string")
        return v

    def strings(self, key: str, v) -> tuple[str, ...]:
        if not isinstance(v, (list, tuple)) or not all(isinstance(e, str) for e in v):
            self.fail(key, v, "must be a list of strings")
        return tuple(v)

    def choice(self, key: str, v, valid: Iterable[str], what: str) -> str:
        valid = tuple(valid)
        if not isinstance(v, str) or v not in valid:
            hint = closest_key(v, valid) if isinstance(v, str) else None
            self.fail(key, v, f"unknown {what}" + (f"; did you mean '{hint}'?" if hint else "")
                      + f" (valid: {', '.join(valid)})")
        return v

    def integer(self, key: str, v, *, minimum=None, maximum=None, reason="") -> int:
        try:
            return check_count(self.source, self._name(key), v, integral_float=True,
                               minimum=-2**63 if minimum is None else minimum, maximum=maximum,
                               reason=reason)
        except InputError as exc:
            self.fail(key, exc.value, exc.reason)

    @overload
    def number(self, key: str, v: Any, *, positive: bool = ..., nonnegative: bool = ...,
               optional: Literal[False] = ..., finite: bool = ...,
               bound: Bound | str | None = ..., maximum: Any = ...) -> float: ...

    @overload
    def number(self, key: str, v: Any, *, positive: bool = ..., nonnegative: bool = ...,
               optional: bool, finite: bool = ..., bound: Bound | str | None = ...,
               maximum: Any = ...) -> float | None: ...

    def number(self, key: str, v, *, positive=False, nonnegative=False, optional=False,
               finite=True, bound: Bound | str | None = None, maximum=None) -> float | None:
        """A float; ``bound`` (a :class:`Bound` or a kind of :data:`BOUNDS`) limits |v|;
        ``maximum`` is ``(bound, reason)``: values above ``bound`` are refused."""
        if v is None and optional:
            return None
        if not _is_real(v):
            self.fail(key, v, "must be a number (SI units)")
        try:
            v = float(v)
        except OverflowError:   # an integer beyond the float range
            self.fail(key, v, "must be a number within the float range")
        self._bound(key, v, maximum)   # the specific physical limit first, then the generic
        self._sign(key, v, positive, nonnegative, finite, bound)
        return v

    def array(self, key: str, v, *, positive=False, nonnegative=False, increasing=False,
              length=None, one="reject", finite=True, bound=None,
              maximum=None) -> np.ndarray:
        """A read-only 1-D float array.

        ``length`` is the required number of entries; ``one`` says what a single entry (or a
        scalar) means then: ``"reject"`` it, ``"keep"`` it (a constant) or ``"broadcast"`` it
        to ``length`` entries.  Element errors name the entry, ``key[i]``.
        """
        if _is_real(v):
            v = [v]
        if isinstance(v, np.ndarray):
            ok = v.dtype.kind in "iuf"
        else:
            ok = isinstance(v, (list, tuple)) and all(_is_real(e) for e in v)
        if not ok or np.ndim(v) != 1 or len(v) == 0:
            self.fail(key, _plain(v), "must be a number or a non-empty list of numbers")
        try:
            arr = np.array(v, dtype=float)
        except OverflowError:   # an integer beyond the float range
            self.fail(key, _plain(v), "must be numbers within the float range")
        for i, e in enumerate(arr.tolist()):
            self._bound(f"{key}[{i}]", e, maximum)
            self._sign(f"{key}[{i}]", e, positive, nonnegative, finite, bound)
        if increasing and np.any(np.diff(arr) <= 0):
            i = int(np.argmax(np.diff(arr) <= 0)) + 1
            self.fail(f"{key}[{i}]", float(arr[i]), "must be strictly increasing")
        if length is not None and arr.size != length:
            if arr.size != 1 or one == "reject":
                self.fail(key, _plain(v), f"must have {length} entries (one per breakpoint)"
                          if one == "reject" else
                          f"must have 1 or {length} entries (one per breakpoint)")
            if one == "broadcast":
                arr = np.full(length, arr[0])
        arr.setflags(write=False)
        return arr

    def build(self, cls, rename: Mapping[str, str] | None = None, /, **values):
        """``cls(**values)``, its :class:`InputError` re-labelled with this file and table.

        ``rename`` maps the constructor's field names to the file's keys where they differ.
        """
        try:
            return cls(**values)
        except InputError as exc:
            head, sep, tail = exc.field.partition("[")
            key = (rename or {}).get(head, head) + sep + tail
            raise InputError(self.source, self._name(key), exc.value, exc.reason) from None

    def instance(self, key: str, v, cls, *, optional=False):
        if v is None and optional:
            return None
        if not isinstance(v, cls):
            self.fail(key, v, f"must be a {cls.__name__}" + (" or None" if optional else ""))
        return v

    def instances(self, key: str, v, cls) -> tuple:
        if not isinstance(v, (list, tuple)):
            self.fail(key, v, f"must be a tuple of {cls.__name__}")
        for k, item in enumerate(v):
            self.instance(f"{key}[{k}]", item, cls)
        return tuple(v)

    def _bound(self, key, v, maximum):
        if maximum is not None and math.isfinite(v) and v > maximum[0]:
            self.fail(key, v, f"must be <= {maximum[0]:g}: {maximum[1]}")

    def _sign(self, key, v, positive, nonnegative, finite=True, bound=None):
        if math.isnan(v) or (finite and not math.isfinite(v)):
            self.fail(key, v, "must be finite (no NaN or inf)")
        if positive and v <= 0:
            self.fail(key, v, "must be positive")
        if nonnegative and v < 0:
            self.fail(key, v, "must be >= 0")
        if math.isfinite(v):
            check_bound(self.source, self._name(key), v, bound, positive)


def _plain(v):
    """``v`` for an error message (arrays as lists)."""
    return v.tolist() if isinstance(v, np.ndarray) else v


def read_toml(path, what: str) -> tuple[dict, str]:
    """The parsed TOML of the input file ``path`` (read defensively,
    :func:`gnc_slosh._validate.read_text_file`) and its name for error messages; a syntax
    error is a :class:`~gnc_slosh.errors.TomlSyntaxError` naming the line and column.  Every
    TOML reader (vehicle, controller, dispersions, requirements) reads through here."""
    import tomllib
    from pathlib import Path

    from .._validate import read_text_file

    src = str(Path(path))
    text = read_text_file(Path(path), what)
    try:
        return tomllib.loads(text), src
    except tomllib.TOMLDecodeError as e:
        raise TomlSyntaxError.from_decode_error(src, e, text) from None


def set_fields(obj, **values) -> None:
    """Store checked values on a frozen dataclass instance (inside ``__post_init__``)."""
    for name, value in values.items():
        object.__setattr__(obj, name, value)


#: Rules for :func:`check_numbers` (keyword arguments of :meth:`Check.number`).
ANY: dict = {}
POSITIVE = {"positive": True}
NONNEGATIVE = {"nonnegative": True}
OPTIONAL_POSITIVE = {"positive": True, "optional": True}
OPTIONAL_NONNEGATIVE = {"nonnegative": True, "optional": True}
OPTIONAL = {"optional": True}


def rule(base: dict, bound: str) -> dict:
    """``base`` (one of the rules above) with the magnitude bound of kind ``bound``
    (:data:`gnc_slosh._validate.BOUNDS`)."""
    return {**base, "bound": bound}


def check_numbers(obj, check: Check, **rules) -> None:
    """Check and store the scalar fields of ``obj`` named in ``rules`` (name -> rule)."""
    set_fields(obj, **{name: check.number(name, getattr(obj, name), **rule)
                       for name, rule in rules.items()})


class Table(Check):
    """A view of one TOML table: raw values by key, unknown-key checks, re-labelled errors.

    Parameters
    ----------
    source : str
        File path used in error messages.
    prefix : str
        Dotted location of the table, e.g. ``"tanks[LOX]"``.
    data : dict
        The parsed TOML table.
    """

    def __init__(self, source: str, prefix: str, data: Any):
        super().__init__(source, prefix)
        if not isinstance(data, dict):
            raise InputError(source, prefix, data, "must be a table")
        self.data = data

    def check_keys(self, valid: Iterable[str]) -> None:
        """Raise :class:`UnknownKeyError` for the first key not in ``valid``."""
        valid = list(valid)
        for key in self.data:
            if key not in valid:
                raise UnknownKeyError(self.source, self._name(key), valid)

    def has(self, key: str) -> bool:
        return key in self.data

    def get(self, key: str, default=_MISSING):
        """The raw value of ``key`` (``default`` when absent; required when no default)."""
        if key in self.data:
            return self.data[key]
        if default is _MISSING:
            raise InputError(self.source, self._name(key), None, "required field is missing")
        return default

    def values(self, required: Iterable[str], **defaults) -> dict:
        """The table's values: every ``required`` key must be present, ``defaults`` fill in."""
        for key in required:
            self.get(key)
        return {**defaults, **self.data}

    def make(self, cls, keys: Iterable[str] | None = None, **defaults):
        """Build the dataclass ``cls`` from this table, whose keys are ``cls``'s fields.

        Keys not in ``keys`` (default: every field of ``cls``; the readers pass the
        section's keys from :mod:`~gnc_slosh.description.schema`) are rejected, every
        accepted field without a default (in ``cls`` or in ``defaults``) must be present;
        the constructor checks the values.
        """
        fields = dataclasses.fields(cls)
        keys = [f.name for f in fields] if keys is None else list(keys)
        self.check_keys(keys)
        fields = tuple(f for f in fields if f.name in keys)
        required = [f.name for f in fields if f.default is dataclasses.MISSING
                    and f.default_factory is dataclasses.MISSING and f.name not in defaults]
        return self.build(cls, None, **self.values(required, **defaults))

    def table(self, key: str) -> "Table":
        return Table(self.source, self._name(key), self.get(key))

    def tables(self, key: str) -> list["Table"]:
        v = self.get(key, [])
        if not isinstance(v, list):
            raise InputError(self.source, self._name(key), v, "must be an array of tables")
        out = []
        for k, item in enumerate(v):
            name = item.get("name", k) if isinstance(item, dict) else k
            out.append(Table(self.source, f"{self._name(key)}[{name}]", item))
        return out
