"""Shared fixtures: real meshes built once per test session."""

import os

import pytest

os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")


@pytest.fixture(scope="session")
def bunny_quads():
    """pymeshlab's bunny scan, decimated to 1000 triangles and paired into quads (real data)."""
    from mr import datasets

    return datasets.quad_scan("bunny", 1000)
