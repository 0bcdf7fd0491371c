"""An installed (non-editable) mr finds its shipped meshes wherever it is installed.

The wheel is built offline from a copy of the source (pip, setuptools from the environment,
no build isolation), unpacked with ``pip install --target`` and imported from another working
directory, so neither the clone nor an editable install can answer for it. CI (``.ci/run``)
also installs into a fresh venv with its dependencies and runs ``mr demo`` there.
"""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import mr
from mr import datasets

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = sorted(p.name for p in (ROOT / "data").glob("*.ply"))



def _pip(*args, cwd):
    run = subprocess.run([sys.executable, "-m", "pip", *args], cwd=cwd, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    assert (ROOT / "setup.py").exists(), "the packaging tests run from the source checkout"
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "setup.py", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(ROOT / "mr", src / "mr", ignore=ignore)
    shutil.copytree(ROOT / "data", src / "data", ignore=ignore)
    out = tmp_path_factory.mktemp("wheel")
    _pip("wheel", "--quiet", "--no-deps", "--no-index", "--no-build-isolation", "-w", str(out), str(src), cwd=out)
    (whl,) = out.glob("mr-*.whl")
    return whl


def test_wheel_ships_every_subpackage_and_the_meshes(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    packages = sorted(p.parent.relative_to(ROOT).as_posix() for p in (ROOT / "mr").rglob("__init__.py"))
    for pkg in packages:
        assert f"{pkg}/__init__.py" in names, f"{pkg} is missing from the wheel"
    for name in SHIPPED + ["README.md", "__init__.py"]:
        assert f"mr/data/{name}" in names
    assert "mr/data/make_data.py" not in names  # the generator stays in the repository


def test_installed_package_loads_its_data_from_anywhere(wheel, tmp_path):
    target = tmp_path / "site"
    _pip("install", "--quiet", "--no-deps", "--no-index", "--target", str(target), str(wheel), cwd=tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    code = (
        "import sys, mr; from mr import datasets\n"
        "m = datasets.load_data('bunny_base')\n"
        "print(mr.__file__); print(datasets.DATA_DIR); print(m.n_faces)\n"
    )
    env = {"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin", "PYVISTA_OFF_SCREEN": "true"}
    run = subprocess.run([sys.executable, "-c", code], cwd=elsewhere, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    mod, data, faces = run.stdout.split()
    assert Path(mod).is_relative_to(target) and Path(data) == target / "mr" / "data"
    assert int(faces) == datasets.load_data("bunny_base").n_faces


def test_data_dir_holds_what_ships():
    assert sorted(p.name for p in datasets.DATA_DIR.glob("*.ply")) == SHIPPED
    assert datasets.data_path("README.md").is_file()
    assert isinstance(datasets.load_data("bunny_base.ply"), mr.Mesh)
