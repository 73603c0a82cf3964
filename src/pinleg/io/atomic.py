"""Files written whole or not at all: write to a temporary file beside the target, then rename."""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

from .. import _interrupt as interrupt


def umask() -> int:
    """The process umask (os.umask only reads it by setting it: set, then restore)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_atomic(path, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file and an atomic rename; returns the path.

    The file gets the usual mode under the umask (mkstemp alone would leave it private, 0600)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    interrupt.check()
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
        os.chmod(tmp, 0o666 & ~umask())
        interrupt.check()
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


#: A marked region of a text file: ``<!-- BEGIN name ... -->`` up to ``<!-- END name -->``, both lines kept.
_REGION = r"(<!-- BEGIN {name}\b[^\n]*-->\n)(.*?)(<!-- END {name} -->)"


def replace_regions(text: str, regions: dict[str, str], where: str = "the text") -> str:
    """``text`` with the body of each marked region ``name`` replaced by ``regions[name]`` (a trailing newline
    added). A region that is missing, or marked twice, is an :class:`~pinleg.errors.OptionError` naming it."""
    from ..errors import OptionError

    for name, body in regions.items():
        pattern = re.compile(_REGION.format(name=re.escape(name)), re.S)
        matches = list(pattern.finditer(text))
        if len(matches) != 1:
            raise OptionError(f"{where} has {len(matches)} regions marked '<!-- BEGIN {name} -->' ... "
                              f"'<!-- END {name} -->' (need exactly one)")
        match = matches[0]
        text = text[:match.end(1)] + body.rstrip("\n") + "\n" + text[match.start(3):]
    return text


def rewrite_regions(path, regions: dict[str, str]) -> Path:
    """Replace the marked regions of the file ``path`` (:func:`replace_regions`), written whole or not at all."""
    path = Path(path)
    return write_atomic(path, replace_regions(path.read_text(), regions, where=str(path)))
