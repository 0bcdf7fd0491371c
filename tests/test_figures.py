"""mr.figures: every paper figure is written as a small, non-blank PNG (the Figure-13 pipeline
itself is tested in tests/test_editor.py)."""

import os

import numpy as np
import pytest

os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")

from mr import figures  # noqa: E402

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    return out, figures.write_all(out)


def test_write_all_writes_every_figure(written):
    out, paths = written
    assert [p.name for p in paths] == [f"{name}.png" for name in figures.FIGURES]
    assert all(p.parent == out for p in paths)


@pytest.mark.parametrize("name", list(figures.FIGURES))
def test_png_is_small_and_not_blank(written, name):
    import matplotlib.image as mpimg

    path = written[0] / f"{name}.png"
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert 5_000 < len(data) < 200_000, f"{name}.png is {len(data)} bytes"
    img = mpimg.imread(path)
    h, w = img.shape[:2]
    assert 200 <= w <= 1200 and 200 <= h <= 500, (w, h)
    rgb = img[..., :3]
    assert rgb.std() > 0.02  # not a blank canvas
    # neither a uniform background nor a single colour: a picture has several shades
    assert np.unique((rgb.reshape(-1, 3) * 255).astype(np.uint8), axis=0).shape[0] > 8


def test_figure_data_holds_the_claimed_properties():
    """The data the figures draw: banded inverses, exact round trips, coarse fill."""
    from mr import curves

    gallery = figures.matrix_gallery(22)
    for name, A, Ai in gallery:
        Ad = A.toarray() if hasattr(A, "toarray") else A
        Aid = Ai.toarray() if hasattr(Ai, "toarray") else Ai
        assert np.allclose(Ad @ Aid, np.eye(22), atol=1e-12), name
    # classical inverses are (mostly) dense, the block-factor ones banded
    fill = {name: np.mean(np.abs(Ai.toarray() if hasattr(Ai, "toarray") else Ai) > 1e-12)
            for name, _, Ai in gallery}
    assert fill["K anchored (Eq. 5)"] > 0.9
    assert fill["S_c, corner removed (Eq. 7)"] > 0.5
    assert curves.cyclic_bandwidth(gallery[-1][2]) == 2
    assert curves.cyclic_bandwidth(gallery[-2][2]) <= 3

    Z, Z1, Z2 = figures.faired_terrains()
    assert Z.shape == (53, 53)
    assert np.array_equal(Z1[0], Z[0]) and np.array_equal(Z2[:, -1], Z[:, -1])  # interpolating
    assert np.allclose(curves.unfair_grid(Z2, 0.25, iterations=2), Z, atol=1e-12)
    def roughness(G):  # squared second differences along both grid directions
        return np.sum(np.diff(G, 2, axis=0) ** 2) + np.sum(np.diff(G, 2, axis=1) ** 2)

    assert roughness(Z2) < roughness(Z1) < roughness(Z)


def _readme_images():
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")
    return re.findall(r"!\[[^\]]*\]\(docs/images/([^)/]+)\.png\)", readme)


def test_every_readme_image_is_written_by_mr_figures():
    """`mr figures docs/images` regenerates every picture the README shows."""
    names = _readme_images()
    assert "figure13" in names and len(names) >= 5  # the parser found the links
    missing = sorted(set(names) - set(figures.FIGURES))
    assert not missing, f"README images not produced by mr.figures.FIGURES: {missing}"


def test_cli_figures_without_matplotlib_says_what_to_install(tmp_path, monkeypatch, capsys):
    import sys

    from mr.cli import main

    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib raises ImportError
    assert main(["figures", str(tmp_path / "figs")]) == 2
    assert "pip install 'mr[notebooks]'" in capsys.readouterr().err
