"""test/conftest.py's marker tables name tests that exist (a renamed test would silently lose its marker)."""

from __future__ import annotations

import re
from pathlib import Path

import conftest

TEST_ROOT = Path(__file__).resolve().parent


def test_every_listed_test_is_defined_in_its_module() -> None:
    for test in sorted(conftest._ROS_TESTS | conftest._TIMING_TESTS):
        module, name = test.split("::")
        source = (TEST_ROOT / module).read_text()
        assert re.search(rf"^def {re.escape(name)}\(", source, re.MULTILINE), f"{test}: no such test"


def test_every_dds_free_exception_is_a_node_test_module() -> None:
    for module in conftest._DDS_FREE:
        assert module.split("/")[0] in conftest._ROS_FOLDERS and (TEST_ROOT / module).is_file(), module
