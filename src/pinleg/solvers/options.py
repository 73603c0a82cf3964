"""Solver options: one frozen dataclass per method, checked in one place.

A method declares its options as a frozen dataclass derived from :class:`SolverOptions`, one field per option,
each made by one of the field helpers below, which carry the check in the field's metadata::

    @dataclass(frozen=True)
    class CCDOptions(SolverOptions):
        tol: float = real(1e-9, above=0.0, unit="m")          # overrides the base default
        stall: float = real(1e-15, at_least=0.0, unit="m")
        restarts: int = integer(5, minimum=0)
        seed: int = integer(0, minimum=0)

    class CCDSolver(BatchSolver):
        name = "ccd"
        Options = CCDOptions

``SolverOptions.__post_init__`` runs every field's check, stores the normalised value (a Python float, int,
bool, str, Path or None) and then calls :meth:`SolverOptions.check` for rules across fields. The options are
therefore hashable and compare by value: pinleg keys its cache of reusable solvers on them.
:func:`build_options` makes them from keyword arguments for one method, refusing unknown names with the list of
valid ones; every error is an :class:`~pinleg.errors.OptionError` that names the option and the method.
"""

from __future__ import annotations

import math
import numbers
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import is_count
from ..errors import OptionError


class OptionValueError(OptionError):
    """An option value that its field refuses; ``name`` is the option, ``need`` what it must be (or ``detail``
    what is wrong with it, e.g. "no file x.npz")."""

    def __init__(self, name: str, need: str, value: Any, method: str = "", detail: str = ""):
        where = f"option {name!r}" + (f" of method {method!r}" if method else "")
        super().__init__(f"{where}: {detail}" if detail else f"{where} must be {need}, got {value!r}")
        self.name, self.need, self.value, self.detail = name, need, value, detail


# ------------------------------------------------------------------------------------------- field checks
def _is_bool(value) -> bool:
    return isinstance(value, (bool, np.bool_))


@dataclass(frozen=True)
class Real:
    """A finite real number (a bool refused), stored as float: ``above`` < x (or ``at_least`` <= x), and x <
    ``below`` (or x <= ``at_most``); ``optional``: None is accepted too."""

    above: float | None = None
    at_least: float | None = None
    below: float | None = None
    at_most: float | None = None
    optional: bool = False
    unit: str = ""

    def need(self) -> str:
        parts = [f"> {self.above:g}" if self.above is not None else "",
                 f">= {self.at_least:g}" if self.at_least is not None else "",
                 f"< {self.below:g}" if self.below is not None else "",
                 f"<= {self.at_most:g}" if self.at_most is not None else ""]
        text = " and ".join(p for p in parts if p) or "a finite number"
        text += f" ({self.unit})" if self.unit else ""
        return text + (" or None" if self.optional else "")

    def __call__(self, name, value):
        if value is None and self.optional:
            return None
        if _is_bool(value) or not isinstance(value, numbers.Real) or not math.isfinite(value):
            raise OptionValueError(name, "a finite number" + (" or None" if self.optional else ""), value)
        x = float(value)
        low = (self.above is None or x > self.above) and (self.at_least is None or x >= self.at_least)
        high = (self.below is None or x < self.below) and (self.at_most is None or x <= self.at_most)
        if not (low and high):
            raise OptionValueError(name, self.need(), value)
        return x


@dataclass(frozen=True)
class Integer:
    """An integer (Python's or numpy's, a bool refused) >= ``minimum``, stored as int."""

    minimum: int = 0

    def __call__(self, name, value):
        if _is_bool(value) or not isinstance(value, (int, np.integer)):
            raise OptionValueError(name, "an integer", value)
        if not is_count(value, self.minimum):
            raise OptionValueError(name, f"an integer >= {self.minimum}", value)
        return int(value)


@dataclass(frozen=True)
class Flag:
    """True or False (numpy's bools too), stored as bool."""

    def __call__(self, name, value):
        if not _is_bool(value):
            raise OptionValueError(name, "True or False", value)
        return bool(value)


@dataclass(frozen=True)
class Choice:
    """One of ``values`` (same value and kind: 1 stands for 1, True does not), stored as that value."""

    values: tuple

    def __call__(self, name, value):
        for v in self.values:
            if (_is_bool(value) == _is_bool(v) and isinstance(value, str) == isinstance(v, str)
                    and isinstance(value, (str, numbers.Number)) and value == v):
                return v
        raise OptionValueError(name, "one of " + ", ".join(repr(v) for v in self.values), value)


@dataclass(frozen=True)
class Folder:
    """A folder path (str or os.PathLike), stored as an expanded Path; ``optional``: None too."""

    optional: bool = True

    def __call__(self, name, value):
        if value is None and self.optional:
            return None
        if not isinstance(value, (str, os.PathLike)):
            raise OptionValueError(name, "a folder path" + (" or None" if self.optional else ""), value)
        return Path(value).expanduser()


@dataclass(frozen=True)
class File:
    """An existing file (str or os.PathLike) whose name ends with ``suffix``, stored as an expanded Path;
    ``optional``: None too."""

    suffix: str = ""
    optional: bool = True

    def __call__(self, name, value):
        if value is None and self.optional:
            return None
        kind = f"a {self.suffix} path" if self.suffix else "a file path"
        if not isinstance(value, (str, os.PathLike)):
            raise OptionValueError(name, ("None or " if self.optional else "") + kind, value)
        path = Path(value).expanduser()
        if not path.is_file():
            raise OptionValueError(name, kind, value, detail=f"no file {path}")
        return path


def _option(default, check, doc: str):
    return field(default=default, metadata={"check": check, "doc": doc})


def real(default: float | None, *, above: float | None = None, at_least: float | None = None,
         below: float | None = None, at_most: float | None = None, optional: bool = False, unit: str = "",
         doc: str = "") -> Any:
    """A real option (see :class:`Real`); ``default`` None needs ``optional=True``."""
    return _option(default, Real(above, at_least, below, at_most, optional, unit), doc)


def integer(default: int, *, minimum: int = 0, doc: str = "") -> Any:
    """An integer option >= ``minimum``."""
    return _option(default, Integer(minimum), doc)


def flag(default: bool, *, doc: str = "") -> Any:
    """A True/False option."""
    return _option(default, Flag(), doc)


def choice(default, values: tuple, *, doc: str = "") -> Any:
    """An option that takes one of ``values``."""
    return _option(default, Choice(tuple(values)), doc)


def file(default=None, *, suffix: str = "", doc: str = "") -> Any:
    """An existing-file path option (None allowed)."""
    return _option(default, File(suffix), doc)


def folder(default=None, *, doc: str = "") -> Any:
    """A folder path option (None allowed)."""
    return _option(default, Folder(), doc)


# ------------------------------------------------------------------------------------------- the options
@dataclass(frozen=True)
class SolverOptions:
    """What every method takes: ``tol`` (m, success threshold on the tip error, > 0) and ``max_iterations``
    (the method's iteration cap, >= 1). Subclasses add their own fields and may override these defaults."""

    tol: float = real(1e-10, above=0.0, unit="m", doc="success threshold on the tip error")
    max_iterations: int = integer(100, minimum=1, doc="iteration cap")

    def __post_init__(self):
        for f in fields(self):
            check = f.metadata.get("check")
            if check is not None:
                object.__setattr__(self, f.name, check(f.name, getattr(self, f.name)))
        self.check()

    def check(self) -> None:
        """Rules across fields (e.g. lmdls' up > 1 > down); raise :class:`OptionValueError`. None by default."""

    @classmethod
    def names(cls) -> list[str]:
        """The option names, in declaration order."""
        return [f.name for f in fields(cls)]

    @classmethod
    def defaults(cls) -> dict:
        """Option name -> default value."""
        return {f.name: f.default for f in fields(cls)}   # every option has a default (the field helpers)

    def as_dict(self) -> dict:
        """Option name -> value (a plain dict, e.g. for a results file)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def build_options(cls: type[SolverOptions], method: str, given: dict) -> SolverOptions:
    """``cls(**given)`` for ``method``, or an :class:`OptionError` naming the method: unknown names listed with
    the valid ones, refused values with what they must be."""
    unknown = set(given) - set(cls.names())
    if unknown:
        raise OptionError(f"unknown option(s) {sorted(unknown)} for method {method!r}; "
                          f"options are: {sorted(cls.names())}")
    try:
        return cls(**given)
    except OptionValueError as exc:
        raise OptionValueError(exc.name, exc.need, exc.value, method, exc.detail) from None

