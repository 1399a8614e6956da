"""Register terrainrun's ids with Gymnasium as soon as Gymnasium is imported, without importing it.

Gymnasium 1.x has no entry-point plugin system, so ``gym.make("terrainrun/LizardSolid-v5")`` would
need an ``import terrainrun`` first (or the module-prefix form
``gym.make("terrainrun:terrainrun/LizardSolid-v5")``, which imports it). The installed
``terrainrun-gymnasium.pth`` imports this small module at interpreter start, and ``import
terrainrun`` does too; it only installs an import hook (no Gymnasium, MuJoCo or NumPy import) that
registers the envs right after ``gymnasium.envs`` finishes loading, or registers them at once when
Gymnasium is already loaded. So ``terrainrun.envs.registration`` (which imports Gymnasium) and
``warnings`` are imported inside the hook, never at module level.
"""
from __future__ import annotations

import importlib.abc
import importlib.util
import sys

_TARGET = "gymnasium.envs"


class _RegisterAfterLoad(importlib.abc.Loader):
    def __init__(self, loader):
        self._loader = loader

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module):
        self._loader.exec_module(module)
        partial = sys.modules.get("terrainrun.envs.registration")
        if partial is not None and not hasattr(partial, "register_envs"):
            # gymnasium.envs is being loaded *by* terrainrun.envs.registration (e.g. the first
            # import is ``terrainrun.envs.lizard``); terrainrun.envs registers when it finishes.
            return
        try:
            from terrainrun.envs.registration import register_envs
            register_envs()
        except Exception as err:  # never break ``import gymnasium``
            import warnings
            warnings.warn(f"terrainrun: could not register Gymnasium envs: {err!r}", stacklevel=2)


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path, target=None):
        if fullname != _TARGET:
            return None
        sys.meta_path.remove(self)
        try:
            spec = importlib.util.find_spec(fullname)
        finally:
            pass
        if spec is None or spec.loader is None:
            return spec
        spec.loader = _RegisterAfterLoad(spec.loader)
        return spec


def install() -> None:
    if _TARGET in sys.modules:
        from terrainrun.envs.registration import register_envs
        register_envs()
        return
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())


install()
