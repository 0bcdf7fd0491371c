"""Shared fixtures (real meshes built once per test session) and the ``slow`` marker."""

import os

import pytest

os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")

#: Tests that `make check` leaves out (``-m "not slow"``; `make test` and CI run them), by node id
#: prefix: a whole file, or one test. Measured with ``pytest --durations=30``: the benchmark smoke
#: tests run every benchmark script (~13 s), figure generation renders every figure (~35 s), the
#: CLI test runs the full demo.
SLOW = (
    "tests/test_bench_smoke.py::",
    "tests/test_figures.py::",
    "tests/test_editor.py::test_cli_demo_and_edit",
)


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.nodeid.startswith(SLOW):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def bunny_quads():
    """pymeshlab's bunny scan, decimated to 1000 triangles and paired into quads (real data)."""
    from mr import datasets

    return datasets.quad_scan("bunny", 1000)
