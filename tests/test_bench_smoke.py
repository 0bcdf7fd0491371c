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


def test_update_replaces_only_the_rerun_sections():
    spec = importlib.util.spec_from_file_location("run_all", BENCH[0].parent / "run_all.py")
    run_all = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(run_all)
    old = "# Benchmarks\n\nheader\nRe-run on 2000-01-01 (x): a.\n\n## A\n\nold a\n\n## B\n\nold b\n"
    new = run_all._update(old, ["## B\n\nnew b", "## C\n\nnew c"], ["b", "c"])
    assert "old a" in new and "old b" not in new and "new b" in new and new.index("new c") > new.index("new b")
    assert new.count("Re-run on ") == 1 and "2000-01-01" not in new and new.count("## ") == 3
    again = run_all._update(new, ["## A\n\nnewer a"], ["a"])  # the same day: names accumulate
    assert "): b, c, a." in again and "newer a" in again
