"""URDF in, Pinocchio models out: reading a URDF from a file or from its text, and pinleg's comfort element.

Comfort zones travel inside the URDF as a namespaced child of each joint,
``<pinleg:comfort lower="..." upper="..."/>`` (radians, like ``<limit>``), with ``xmlns:pinleg="urn:pinleg:urdf"``
declared on ``<robot>``. URDF parsers skip elements they do not know (Pinocchio's, urdfdom's and yourdfpy's were
checked), so such a file loads everywhere. A ``NAME.comfort.json`` beside ``NAME.urdf`` is the older place.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import warnings
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path
from typing import NamedTuple

import pinocchio as pin

from ..errors import ModelError

#: XML namespace of pinleg's own URDF elements.
NAMESPACE = "urn:pinleg:urdf"
COMFORT_TAG = f"{{{NAMESPACE}}}comfort"


class UrdfSource(NamedTuple):
    """A URDF's text, the file it came from (None for text given directly) and a label for messages."""

    text: str
    path: Path | None
    label: str


def read_urdf(urdf: str | os.PathLike | bytes) -> UrdfSource:
    """A URDF from a file path or from its text (a string that starts with ``<``, as ``build_leg_urdf`` returns)."""
    if isinstance(urdf, bytes):
        urdf = urdf.decode("utf-8", "replace")
    if isinstance(urdf, str) and _looks_like_xml(urdf):
        return UrdfSource(urdf, None, "the URDF text")
    if not isinstance(urdf, (str, os.PathLike)):
        raise ModelError(f"path must be a URDF file path or URDF text (as build_leg_urdf returns), got {urdf!r}")
    path = Path(urdf)
    if not path.is_file():
        raise ModelError(f"URDF file not found: {path} (give the path of a .urdf file, or the URDF text itself, "
                         "which starts with '<')")
    try:
        text = path.read_bytes().decode("utf-8", "replace")
    except OSError as exc:
        raise ModelError(f"cannot read URDF {path}: {exc.strerror or exc}") from None
    return UrdfSource(text, path, path.name)


def _looks_like_xml(s: str) -> bool:
    head = s.lstrip()
    return head.startswith("<") or "<robot" in s


def build_models(source: UrdfSource, package_dirs=()) -> tuple[pin.Model, pin.GeometryModel | None]:
    """The Pinocchio model of a URDF and its visual geometry (None when meshes cannot be found).

    ``package://`` meshes resolve against ``package_dirs`` and the folders above the URDF file (example-robot-data's
    layout among them). urdfdom's complaints on the C++ stderr become the :class:`ModelError`'s message."""
    try:
        with warnings.catch_warnings(), _captured_stderr() as parser_log:
            warnings.simplefilter("ignore")
            model = pin.buildModelFromXML(source.text)
    except Exception as exc:  # Pinocchio raises a bare RuntimeError/ValueError on bad XML
        first_line = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        said = [ln.split("Error:", 1)[1].strip() for ln in parser_log.text.splitlines() if "Error:" in ln]
        detail = said[0] if said else first_line
        detail = f"invalid XML ({detail})" if detail.startswith("Error=XML") else detail
        where = source.path if source.path is not None else source.label
        raise ModelError(f"cannot read URDF {where}: {detail}") from None
    dirs = [str(d) for d in (package_dirs or [])]
    if source.path is not None:
        dirs += [str(p) for p in source.path.resolve().parents[:6]]
    try:
        with _captured_stderr():
            if source.path is not None:  # relative mesh paths resolve against the file's folder
                visual = pin.buildGeomFromUrdf(model, str(source.path), pin.GeometryType.VISUAL, package_dirs=dirs)
            else:
                visual = pin.buildGeomFromUrdfString(model, source.text, pin.GeometryType.VISUAL, package_dirs=dirs)
    except Exception:  # meshes not found: the chain still works, only the viewer loses its geometry
        visual = None
    return model, visual


def comfort_elements(text: str) -> dict[str, tuple[float, float]]:
    """The ``<pinleg:comfort lower upper/>`` zones (rad) of a URDF's joints, keyed by joint name (maybe empty)."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return {}  # Pinocchio has read it: a parser difference, not a comfort zone
    zones = {}
    for joint in root.iter("joint"):
        element = joint.find(COMFORT_TAG)
        if element is None:
            continue
        name = joint.get("name", "?")
        try:
            zones[name] = (float(element.attrib["lower"]), float(element.attrib["upper"]))
        except (KeyError, ValueError):
            raise ModelError(f"the comfort element of joint {name!r} needs numeric lower and upper (rad), "
                             f"got {dict(element.attrib)}") from None
    return zones


def with_comfort_elements(text: str, zones: dict[str, tuple[float, float]]) -> str:
    """URDF text with a ``<pinleg:comfort>`` element in each joint named in ``zones`` (rad), pretty-printed."""
    ET.register_namespace("pinleg", NAMESPACE)
    root = ET.fromstring(text)
    joints = {j.get("name"): j for j in root.iter("joint")}
    missing = sorted(set(zones) - set(joints))
    if missing:
        raise ModelError(f"comfort zones name joints not in the URDF: {missing}")
    for name, (lo, hi) in zones.items():
        for old in joints[name].findall(COMFORT_TAG):
            joints[name].remove(old)
        ET.SubElement(joints[name], COMFORT_TAG, lower=repr(float(lo)), upper=repr(float(hi)))
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def comfort_path(urdf_path: str | os.PathLike) -> Path:
    """Where a URDF's sidecar comfort zones live: ``NAME.comfort.json`` beside ``NAME.urdf``."""
    p = Path(urdf_path)
    return p.with_name(p.stem + ".comfort.json")


def load_comfort(path) -> dict[str, tuple[float, float]]:
    """Read a comfort file: ``{"comfort_zones_rad": {"joint": [lower_rad, upper_rad], ...}}``."""
    try:
        data = json.loads(Path(path).read_text())
        return {str(k): (float(v[0]), float(v[1])) for k, v in data["comfort_zones_rad"].items()}
    except (OSError, ValueError, KeyError, TypeError, IndexError) as exc:
        raise ModelError(f"cannot read comfort zones from {path}: {exc}") from None


def human_urdf_path() -> Path:
    """example-robot-data's ``human_description/robots/human.urdf``, found through the installed distribution."""
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise ModelError("the human model needs example-robot-data: pip install example-robot-data") from None
    for f in dist.files or []:
        if str(f).endswith("human_description/robots/human.urdf"):
            return Path(str(dist.locate_file(f))).resolve()
    raise ModelError("example-robot-data has no human_description/robots/human.urdf; reinstall it")


class _captured_stderr:
    """Collect what C++ code writes on file descriptor 2 (urdfdom's parse errors) instead of printing it; the text
    is in ``.text`` after the block. A no-op (nothing captured) where fd 2 cannot be duplicated."""

    def __enter__(self):
        self.text, self._saved = "", None
        try:
            sys.stderr.flush()
            self._file = tempfile.TemporaryFile()
            self._saved = os.dup(2)
            os.dup2(self._file.fileno(), 2)
        except (OSError, ValueError, AttributeError):
            self._saved = None
        return self

    def __exit__(self, *exc):
        if self._saved is not None:
            os.dup2(self._saved, 2)
            os.close(self._saved)
            self._file.seek(0)
            self.text = self._file.read().decode("utf-8", "replace")
            self._file.close()
        return False
