"""The package ships ``py.typed`` (PEP 561), so type checkers read its annotations."""

import configparser
from pathlib import Path

import dyna_robot

ROOT = Path(dyna_robot.__file__).parent


def test_py_typed_is_in_the_package_and_its_package_data():
    assert (ROOT / "py.typed").is_file()
    setup = configparser.ConfigParser()
    setup.read(ROOT.parent / "setup.cfg")
    assert "py.typed" in setup["options.package_data"]["dyna_robot"].split()
