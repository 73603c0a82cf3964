"""What the wheel ships besides the code: the reference model and the py.typed marker (PEP 561), so that type
checkers read pinleg's annotations in an installed copy."""

import importlib
import re
import sys
from pathlib import Path

import pytest

import pinleg
import pinleg.io.readers

ROOT = Path(__file__).resolve().parents[1]


def test_py_typed_is_in_the_package_and_its_package_data():
    assert (Path(pinleg.__file__).parent / "py.typed").is_file()
    section = re.search(r"^\[tool\.setuptools\.package-data\]\n(.*?)(?=^\[|\Z)", (ROOT / "pyproject.toml").read_text(),
                        re.M | re.S)
    assert section and re.search(r'^pinleg = \[.*"py\.typed".*\]$', section.group(1), re.M)


def test_the_top_level_holds_at_most_eight_modules():
    top = [p.name for p in (ROOT / "src" / "pinleg").glob("*.py") if p.name != "__init__.py"]
    assert len(top) <= 8, top


@pytest.mark.parametrize("old", sorted(pinleg.MOVED_MODULES))
def test_an_old_module_path_imports_the_new_module_with_a_deprecation_warning(old):
    new = importlib.import_module(f"pinleg.{pinleg.MOVED_MODULES[old]}")
    sys.modules.pop(f"pinleg.{old}", None)
    with pytest.warns(DeprecationWarning, match=rf"pinleg\.{old} is deprecated: import {re.escape(new.__name__)}"):
        module = importlib.import_module(f"pinleg.{old}")
    assert module is new


def test_an_old_module_reached_as_an_attribute_warns_and_is_the_new_module():
    sys.modules.pop("pinleg.readers", None)
    pinleg.__dict__.pop("readers", None)
    with pytest.warns(DeprecationWarning, match="pinleg.io.readers"):
        readers = pinleg.readers
    assert readers is pinleg.io.readers
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        pinleg.nothing_here  # noqa: B018
