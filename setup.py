"""What pyproject.toml cannot say: the package list.

``mr`` and every subpackage are discovered (a new ``mr/<name>/`` ships without editing a
list); the repository's top-level ``data/`` folder ships as the package ``mr.data`` (the
meshes and their README, see ``[tool.setuptools.package-data]``), so an installed ``mr``
finds its meshes with :mod:`importlib.resources` wherever it is installed. The generator
``data/make_data.py`` stays in the repository.
"""

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py


class BuildPy(build_py):
    """build_py without the repository-only script ``data/make_data.py``."""

    def find_package_modules(self, package, package_dir):
        return [m for m in super().find_package_modules(package, package_dir)
                if (m[0], m[1]) != ("mr.data", "make_data")]


setup(
    packages=find_packages(include=["mr", "mr.*"]) + ["mr.data"],
    package_dir={"mr.data": "data"},
    cmdclass={"build_py": BuildPy},
)
