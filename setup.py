"""setup.py for colcon's ament_python build type; the project is described in pyproject.toml.

colcon runs ``setup.py install`` and needs the ament files below as ``data_files``:
the resource-index marker (``ros2 run``/``ros2 launch`` find the package by it), the manifest,
the launch files and the example parameters. ``pip install`` reads pyproject.toml; a wheel
(``pip install .``) also puts these data files in the environment's ``share/`` (harmless), an
editable install (``pip install -e .``) does not.
"""

from glob import glob

from setuptools import setup
from setuptools.dist import Distribution

PACKAGE = "ride_comfort_node"


class _Distribution(Distribution):
    """Keeps ``python_requires`` a string after reading pyproject.toml.

    setuptools turns ``requires-python`` into a ``SpecifierSet`` object; colcon reads the
    package's setup data back with ``ast.literal_eval`` of its repr, which fails on that object
    (the setup.cfg path of setuptools gives a string, which colcon expects). The metadata
    written is the same text either way.
    """

    def parse_config_files(self, *args, **kwargs):
        super().parse_config_files(*args, **kwargs)
        for owner in (self, self.metadata):
            spec = getattr(owner, "python_requires", None)
            if spec is not None and not isinstance(spec, str):
                owner.python_requires = str(spec)


setup(
    distclass=_Distribution,
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*.launch.py"))),
        (f"share/{PACKAGE}/config", [f"{PACKAGE}/config/params.yaml"]),
    ],
)
