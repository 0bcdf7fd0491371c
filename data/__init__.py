"""The meshes shipped with mr, installed as the package ``mr.data`` (see README.md here).

Only a marker for :mod:`importlib.resources`; load the meshes with
:func:`mr.datasets.load_data`.
"""
