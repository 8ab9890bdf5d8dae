"""test/conftest.py's marker tables name tests that exist (a renamed test would silently lose its marker)."""

from __future__ import annotations

import re
from pathlib import Path
from types import ModuleType

import pytest

TEST_ROOT = Path(__file__).resolve().parent


@pytest.fixture
def root_conftest(pytestconfig: pytest.Config) -> ModuleType:
    """The conftest.py beside this file, as pytest loaded it (``import conftest`` may find another folder's)."""
    path = TEST_ROOT / "conftest.py"
    found = [p for p in pytestconfig.pluginmanager.get_plugins()
             if isinstance(p, ModuleType) and Path(getattr(p, "__file__", "") or "").resolve() == path]
    assert len(found) == 1, found
    return found[0]


def test_every_listed_test_is_defined_in_its_module(root_conftest: ModuleType) -> None:
    for test in sorted(root_conftest.ROS_TESTS | root_conftest.TIMING_TESTS):
        module, name = test.split("::")
        source = (TEST_ROOT / module).read_text()
        assert re.search(rf"^def {re.escape(name)}\(", source, re.MULTILINE), f"{test}: no such test"


def test_every_dds_free_exception_is_a_node_test_module(root_conftest: ModuleType) -> None:
    for module in root_conftest.DDS_FREE:
        assert module.split("/")[0] in root_conftest.ROS_FOLDERS and (TEST_ROOT / module).is_file(), module
