"""Values of an OpenSim XML document read as OpenSim reads them: text trimmed, numbers separated by blanks,
``true``/``false`` flags; the document itself parsed with the file named in every error."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import ModelError


class Source(NamedTuple):
    """Where an element comes from, for error messages: the file (or ``<text>``) and the element's name."""

    file: str
    where: str

    def error(self, what: str) -> ModelError:
        """A :class:`ModelError` naming the file, the element and what is wrong."""
        return ModelError(f"{self.file}: {self.where}: {what}")

    def inside(self, element: ET.Element) -> Source:
        """The source of a child element: its tag and name appended to the location."""
        name = element.get("name")
        label = f"{element.tag} '{name}'" if name else element.tag
        return Source(self.file, f"{self.where} > {label}" if self.where else label)


def parse_document(path_or_text: str | Path) -> tuple[ET.Element, str, Path | None]:
    """The root element of an .osim file or XML text, the label errors name it by and its folder (None for
    text). A missing file or malformed XML is a :class:`ModelError`."""
    text = str(path_or_text)
    if text.lstrip().startswith("<"):
        label, folder, data = "<osim text>", None, text
    else:
        path = Path(text)
        label, folder = str(path), path.parent
        if not path.is_file():
            raise ModelError(f"{path}: no such model file; give the path of an OpenSim .osim file")
        try:
            data = path.read_text(encoding="utf-8", errors="replace")
        except OSError as exc:
            raise ModelError(f"{path}: cannot be read ({exc.strerror})") from exc
    try:
        root = ET.fromstring(_SCOPED_TAG.sub(r"<\1\2__", data))
    except ET.ParseError as exc:
        raise ModelError(f"{label}: malformed XML ({exc})") from exc
    return root, label, folder


#: OpenSim writes some tags with a C++ scope (``<HuntCrossleyForce::ContactParametersSet>``), which XML does
#: not allow; they are read as ``HuntCrossleyForce__ContactParametersSet``
_SCOPED_TAG = re.compile(r"<(/?)([A-Za-z_][\w.]*)::")


def text_of(element: ET.Element | None) -> str:
    """The element's text, trimmed ('' for a missing element)."""
    if element is None or element.text is None:
        return ""
    return element.text.strip()


def child_text(element: ET.Element, tag: str, default: str = "") -> str:
    """The trimmed text of the first child ``tag`` (``default`` when there is none)."""
    child = element.find(tag)
    return default if child is None else text_of(child)


def numbers(text: str, source: Source, what: str) -> np.ndarray:
    """Blank-separated numbers (float64)."""
    try:
        return np.array([float(tok) for tok in text.replace(",", " ").split()], dtype=float)
    except ValueError:
        raise source.error(f"{what} must be numbers, got '{text[:60]}'") from None


def child_numbers(element: ET.Element, tag: str, source: Source, size: int | None = None,
                  default: np.ndarray | None = None) -> np.ndarray:
    """The numbers of child ``tag``; ``size`` of them if given (``default`` when the child is absent)."""
    child = element.find(tag)
    if child is None or text_of(child) == "":
        if default is not None:
            return np.array(default, dtype=float)
        raise source.error(f"<{tag}> is missing")
    values = numbers(text_of(child), source, f"<{tag}>")
    if size is not None and values.size != size:
        raise source.error(f"<{tag}> must hold {size} numbers, got {values.size}")
    if not np.all(np.isfinite(values)):
        raise source.error(f"<{tag}> holds a value that is not finite")
    return values


def child_float(element: ET.Element, tag: str, source: Source, default: float) -> float:
    """One number from child ``tag`` (``default`` when absent)."""
    return float(child_numbers(element, tag, source, 1, np.array([default]))[0])


def child_flag(element: ET.Element, tag: str, source: Source, default: bool = False) -> bool:
    """A ``true``/``false`` child (``default`` when absent or empty)."""
    value = child_text(element, tag).lower()
    if value == "":
        return default
    if value in ("true", "1"):
        return True
    if value in ("false", "0"):
        return False
    raise source.error(f"<{tag}> must be true or false, got '{value}'")


def child_names(element: ET.Element, tag: str) -> tuple[str, ...]:
    """Blank-separated names of child ``tag`` (empty when absent)."""
    return tuple(child_text(element, tag).split())


def objects(element: ET.Element | None) -> list[ET.Element]:
    """The members of an OpenSim Set: the children of its ``<objects>`` (none for a missing set)."""
    if element is None:
        return []
    holder = element.find("objects")
    return [] if holder is None else list(holder)
