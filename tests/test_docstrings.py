"""Every Examples section in the package runs and shows what it says (doctest of each module)."""

import doctest
import importlib
import pkgutil

import pytest

import mr

MODULES = sorted(m.name for m in pkgutil.walk_packages(mr.__path__, "mr.") if not m.name.endswith("__main__"))


def test_every_module_is_listed():
    assert {"mr.editor.pyramid", "mr.geometry", "mr._core.sparse", "mr.reverse.connectivity"} <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, report=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed (run doctest on it)"
