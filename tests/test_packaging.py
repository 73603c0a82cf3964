"""What the wheel ships besides the code: the reference model and the py.typed marker (PEP 561), so that type
checkers read pinleg's annotations in an installed copy."""

import re
from pathlib import Path

import pinleg

ROOT = Path(__file__).resolve().parents[1]


def test_py_typed_is_in_the_package_and_its_package_data():
    assert (Path(pinleg.__file__).parent / "py.typed").is_file()
    section = re.search(r"^\[tool\.setuptools\.package-data\]\n(.*?)(?=^\[|\Z)", (ROOT / "pyproject.toml").read_text(),
                        re.M | re.S)
    assert section and re.search(r'^pinleg = \[.*"py\.typed".*\]$', section.group(1), re.M)
