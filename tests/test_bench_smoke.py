"""Every benchmark runs (quick sizes) and returns a Markdown section; no timings are asserted."""

import importlib.util
from pathlib import Path

import pytest

BENCH = sorted((Path(__file__).resolve().parent.parent / "bench").glob("bench_*.py"))


@pytest.mark.parametrize("path", BENCH, ids=lambda p: p.stem)
def test_bench_quick(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    text = mod.main(quick=True)
    assert text.lstrip().startswith("## ") and "|" in text
