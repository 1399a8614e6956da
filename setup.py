"""Ships ``terrainrun-gymnasium.pth`` so gym.make("terrainrun/...") works without importing terrainrun
(Gymnasium 1.x has no plugin entry points). Everything else is in pyproject.toml."""
import os

from setuptools import setup
from setuptools.command.build_py import build_py

PTH_NAME = "terrainrun-gymnasium.pth"
PTH_LINE = "import terrainrun._autoregister\n"


def _write_pth(directory):
    os.makedirs(directory, exist_ok=True)
    with open(os.path.join(directory, PTH_NAME), "w", encoding="utf-8") as fh:
        fh.write(PTH_LINE)


class build_py_with_pth(build_py):
    """Regular wheels: the .pth lands at the wheel root, i.e. in site-packages."""

    def run(self):
        super().run()
        if not getattr(self, "editable_mode", False):
            _write_pth(self.build_lib)

    def get_outputs(self, include_bytecode=True):
        outputs = list(super().get_outputs(include_bytecode))
        if not getattr(self, "editable_mode", False):
            outputs.append(os.path.join(self.build_lib, PTH_NAME))
        return outputs


cmdclass = {"build_py": build_py_with_pth}
try:  # editable installs (pip install -e .): add the .pth to the unpacked editable wheel
    from setuptools.command.editable_wheel import editable_wheel

    class editable_wheel_with_pth(editable_wheel):
        def _install_namespaces(self, installation_dir, pth_prefix):
            super()._install_namespaces(installation_dir, pth_prefix)
            _write_pth(installation_dir)

    cmdclass["editable_wheel"] = editable_wheel_with_pth
except ImportError:  # pragma: no cover - very old setuptools
    pass

setup(cmdclass=cmdclass)
