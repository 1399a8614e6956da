"""Loading agent and checkpoint files without running code from them.

stable-baselines3's files are pickles: ``vecnormalize.pkl`` is one, and ``model.zip`` holds
cloudpickled fields (its ``data`` entry: spaces, schedules, buffers) beside torch state dicts
(``policy.pth``, which SB3 itself loads with ``torch.load(weights_only=True)``). A pickle can
name any importable function and call it, so loading a changed file can run anything
(``__reduce__``). terrainrun reads them with a restricted unpickler instead:

* a pickle may name only the globals of ``ALLOWED``: numpy arrays, dtypes and random generators,
  gymnasium spaces, collections' containers and the stable-baselines3 and torch classes its
  files hold (policy class, schedules, buffers, activations); any other name (``os.system``,
  ``builtins.eval``, ...) is refused before it is imported;
* only the data constructors of ``CALLABLE`` may be called; the classes are created without
  running their ``__init__`` (``__new__``, then their state set; ``copyreg._reconstructor`` only
  with a data constructor or ``object`` as its base), and a pickle cannot set attributes of a
  class or of any other global it names (a function's ``__defaults__``, ...);
* protocol 0-2 pickles name Python 2 modules (``copy_reg``, ``__builtin__``): they are mapped to
  Python 3's as ``pickle`` maps them (``_compat_pickle``) before the check, so the check sees the
  object any unpickler would load;
* ``policy.pth`` is read with ``torch.load(weights_only=True)`` (tensors only).

``load_sb3_model`` builds the policy as ``PPO.load`` does (the saved spaces and policy keywords,
the saved weights) and acts through the same ``policy.predict``; ``check_sb3_zip`` checks every
field of a zip this way (and every ``.pth`` member with ``weights_only``) before ``PPO.load``
reads it where a full model is needed (resume, fine-tuning). Normalization statistics are also
written as JSON (``normalization.json`` beside
an agent's vecnormalize.pkl, ``write_normalization``), which terrainrun reads in preference.
"""
from __future__ import annotations

import base64
import importlib
import io
import json
import pickle
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from terrainrun.common import is_finite_number
from terrainrun.training.files import CheckpointError, IntegrityError, atomic_write_json, check_model_file, sha256_file

NORMALIZATION = "normalization.json"
NORMALIZATION_FORMAT = "terrainrun-normalization-1"
MAX_DATA_BYTES = 64 << 20          # a model.zip's 'data' entry (a few kB for a terrainrun policy)
MAX_WEIGHTS_BYTES = 1 << 30        # its policy.pth (about 1 MB for 2 x 256 units)
MAX_PICKLE_BYTES = 64 << 20        # a vecnormalize.pkl (a few kB)

# Classes and functions a pickle of terrainrun's files may name: (module, name).
_NUMPY = [("numpy", "dtype"), ("numpy", "ndarray"),
          *[(m, n) for m in ("numpy._core.multiarray", "numpy.core.multiarray") for n in ("_reconstruct", "scalar")],
          ("numpy._core.numeric", "_frombuffer"), ("numpy.core.numeric", "_frombuffer"),
          ("numpy.random._pickle", "__generator_ctor"), ("numpy.random._pickle", "__bit_generator_ctor"),
          ("numpy.random._pickle", "__randomstate_ctor"),
          ("numpy.random._generator", "Generator"), ("numpy.random.mtrand", "RandomState"),
          ("numpy.random._pcg64", "PCG64"), ("numpy.random._pcg64", "PCG64DXSM"),
          ("numpy.random._mt19937", "MT19937"), ("numpy.random._philox", "Philox"),
          ("numpy.random._sfc64", "SFC64"),
          ("numpy.random.bit_generator", "SeedSequence"),
          ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence")]
_CLASSES = [("collections", "deque"), ("collections", "OrderedDict"),
            ("builtins", "set"), ("builtins", "frozenset"), ("builtins", "complex"), ("builtins", "bytearray"),
            ("builtins", "object"), ("builtins", "bytes"), ("copyreg", "_reconstructor"),
            ("_codecs", "encode"),              # bytes in a protocol 0-2 pickle: encode(text, 'latin1')
            *[(f"gymnasium.spaces.{m}", n) for m, n in (("box", "Box"), ("discrete", "Discrete"),
                                                         ("multi_discrete", "MultiDiscrete"),
                                                         ("multi_binary", "MultiBinary"), ("dict", "Dict"),
                                                         ("tuple", "Tuple"))],
            ("stable_baselines3.common.vec_env.vec_normalize", "VecNormalize"),
            ("stable_baselines3.common.running_mean_std", "RunningMeanStd"),
            ("stable_baselines3.common.policies", "ActorCriticPolicy"),
            ("stable_baselines3.common.buffers", "RolloutBuffer"),
            ("stable_baselines3.common.utils", "FloatSchedule"),
            ("stable_baselines3.common.utils", "ConstantSchedule"),
            ("stable_baselines3.common.utils", "LinearSchedule"),
            ("stable_baselines3.common.torch_layers", "FlattenExtractor"),
            *[("torch.nn.modules.activation", n) for n in ("Tanh", "ReLU", "ELU", "LeakyReLU", "SiLU", "GELU")],
            ("torch.optim.adam", "Adam")]
ALLOWED = frozenset(_NUMPY + _CLASSES)
# of those, what a pickle may call (REDUCE, INST, OBJ): data constructors only. Every other
# allowed class is created with __new__ and its state set, never its __init__.
CALLABLE = frozenset([("numpy", "dtype"), *[(m, n) for m, n in _NUMPY if n in ("_reconstruct", "scalar",
                                                                                "_frombuffer")],
                      *[(m, n) for m, n in _NUMPY if m in ("numpy.random._pickle",)],
                      ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),
                      ("collections", "deque"), ("collections", "OrderedDict"), ("builtins", "set"),
                      ("builtins", "frozenset"), ("builtins", "complex"), ("builtins", "bytearray"),
                      ("builtins", "bytes"), ("copyreg", "_reconstructor"), ("_codecs", "encode")])
_resolved: dict[tuple[str, str], object] = {}
_MISSING = object()


def _resolve(module: str, name: str):
    """The object ``module.name`` (``_MISSING`` where this numpy or torch has no such name)."""
    key = (module, name)
    if key not in _resolved:
        import warnings
        with warnings.catch_warnings():             # numpy.core.* are numpy 1.x names of numpy._core.*
            warnings.simplefilter("ignore")
            try:
                _resolved[key] = getattr(importlib.import_module(module), name)
            except (ImportError, AttributeError):
                _resolved[key] = _MISSING
    return _resolved[key]


_callable_ids: set[int] = set()


def _is_callable_allowed(func) -> bool:
    if not _callable_ids:
        _callable_ids.update(id(obj) for obj in (_resolve(*key) for key in CALLABLE) if obj is not _MISSING)
    return id(func) in _callable_ids


class _Refused(Exception):
    """A pickle named or called something ``ALLOWED`` / ``CALLABLE`` does not list."""


class _RestrictedUnpickler(pickle._Unpickler):        # the Python implementation: its opcodes can be checked
    dispatch = dict(pickle._Unpickler.dispatch)

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._globals: set[int] = set()          # ids of what find_class returned: never BUILD targets

    def find_class(self, module, name):
        if self.proto < 3 and self.fix_imports:  # Python 2 names, mapped as pickle's unpicklers map them
            import _compat_pickle
            if (module, name) in _compat_pickle.NAME_MAPPING:
                module, name = _compat_pickle.NAME_MAPPING[(module, name)]
            elif module in _compat_pickle.IMPORT_MAPPING:
                module = _compat_pickle.IMPORT_MAPPING[module]
        if (module, name) not in ALLOWED:
            raise _Refused(f"it names {module}.{name}")
        obj = _resolve(module, name)
        if obj is _MISSING:
            raise pickle.UnpicklingError(f"{module}.{name} does not exist in the installed packages")
        self._globals.add(id(obj))
        return obj

    def persistent_load(self, pid):
        raise _Refused("it holds a persistent reference")

    def load_reduce(self):
        func, args = self.stack[-2], self.stack[-1]
        if not _is_callable_allowed(func):
            raise _Refused(f"it calls {getattr(func, '__qualname__', type(func).__name__)}")
        if func is _resolve("copyreg", "_reconstructor") and not (
                isinstance(args, tuple) and len(args) == 3
                and (args[1] is object or _is_callable_allowed(args[1]))):
            # _reconstructor(cls, base, state) runs base.__init__(obj, state): a data constructor's only
            base = args[1] if isinstance(args, tuple) and len(args) > 1 else None
            raise _Refused("it runs the __init__ of a class (copyreg._reconstructor with base"
                           f" {getattr(base, '__qualname__', '?')})")
        if func is _resolve("_codecs", "encode") and not (
                isinstance(args, tuple) and 1 <= len(args) <= 2 and isinstance(args[0], str)
                and args[1:] in ((), ("latin1",), ("latin-1",))):
            raise _Refused("it calls _codecs.encode with other than (text, 'latin1')")
        pickle._Unpickler.load_reduce(self)

    def load_newobj(self):
        if not isinstance(self.stack[-2], type):
            raise _Refused("it creates an object of something that is not a class")
        pickle._Unpickler.load_newobj(self)

    def load_newobj_ex(self):
        if not isinstance(self.stack[-3], type):
            raise _Refused("it creates an object of something that is not a class")
        pickle._Unpickler.load_newobj_ex(self)

    def _instantiate(self, klass, args):
        if not _is_callable_allowed(klass):
            raise _Refused(f"it calls {getattr(klass, '__qualname__', klass)!s}")
        pickle._Unpickler._instantiate(self, klass, args)

    def load_build(self):
        if isinstance(self.stack[-2], type):
            raise _Refused("it sets attributes of a class")
        if id(self.stack[-2]) in self._globals:
            raise _Refused(f"it sets attributes of {getattr(self.stack[-2], '__qualname__', 'a global')}")
        pickle._Unpickler.load_build(self)

    dispatch[pickle.REDUCE[0]] = load_reduce
    dispatch[pickle.NEWOBJ[0]] = load_newobj
    dispatch[pickle.NEWOBJ_EX[0]] = load_newobj_ex
    dispatch[pickle.BUILD[0]] = load_build


def restricted_loads(data: bytes, what: str):
    """Unpickle ``data`` (``what`` names it in errors) allowing only ``ALLOWED`` / ``CALLABLE``:
    IntegrityError if it names or calls anything else (it was changed, or is not a terrainrun
    file), CheckpointError if it is truncated or corrupt."""
    try:
        return _RestrictedUnpickler(io.BytesIO(data)).load()
    except _Refused as err:
        raise IntegrityError(f"{what}: not loaded: {err}, which terrainrun's files never hold (a pickle can"
                             " run code when loaded; this one was changed or is not a terrainrun file): restore it"
                             " from the run or agent that wrote it") from None
    except RecursionError:
        raise CheckpointError(f"{what} is corrupt (nested too deeply)") from None
    except Exception as err:  # noqa: BLE001  any unpickling failure of allowed objects is a corrupt file
        raise CheckpointError(f"{what} is truncated or corrupt: {type(err).__name__}: {str(err)[:200]}") from err


# ---------------------------------------------------------------- model.zip
def _zip_member(zf: zipfile.ZipFile, name: str, path: Path, limit: int) -> bytes:
    info = zf.getinfo(name)
    if info.file_size > limit:
        raise CheckpointError(f"model file {str(path)!r}: its {name!r} entry is {info.file_size} bytes,"
                              f" more than the {limit} a stable-baselines3 model of terrainrun holds")
    return zf.read(name)


def check_sb3_zip(path: str | Path) -> dict:
    """The fields of a stable-baselines3 zip's ``data`` entry, each serialized one unpickled with
    ``restricted_loads``; IntegrityError if one names or calls anything else, CheckpointError if
    the zip is not a complete SB3 model. Field names that would replace one of PPO's methods
    (``PPO.load`` sets every field on the model) are refused too."""
    from stable_baselines3 import PPO

    path = Path(path)
    check_model_file(path)
    try:
        with zipfile.ZipFile(path) as zf:
            raw = _zip_member(zf, "data", path, MAX_DATA_BYTES)
            tensors = [n for n in zf.namelist() if n.endswith(".pth")]
        fields = json.loads(raw)
    except (OSError, zipfile.BadZipFile, UnicodeDecodeError, ValueError, RecursionError) as err:
        raise CheckpointError(f"model file {str(path)!r} could not be loaded: its 'data' entry is not JSON"
                              f" ({type(err).__name__}: {str(err)[:200]})") from err
    if not isinstance(fields, dict):
        raise CheckpointError(f"model file {str(path)!r} could not be loaded: its 'data' entry is a"
                              f" {type(fields).__name__}, not a mapping of fields")
    out = {}
    for key, value in fields.items():
        if callable(getattr(PPO, key, None)):
            raise IntegrityError(f"model file {str(path)!r}: not loaded: its field {key!r} would replace"
                                 " PPO's method of that name; restore the file from the run that wrote it")
        if isinstance(value, dict) and ":serialized:" in value:
            try:
                blob = base64.b64decode(value[":serialized:"], validate=True)
            except (ValueError, TypeError) as err:
                raise CheckpointError(f"model file {str(path)!r}: field {key!r} is corrupt ({err})") from err
            out[key] = restricted_loads(blob, f"model file {str(path)!r} (field {key!r})")
        else:
            out[key] = value
    for member in tensors:        # every .pth PPO.load reads (policy, optimizer, pytorch_variables): tensors only
        load_state_dict(path, member)
    return out


def load_state_dict(path: str | Path, member: str = "policy.pth") -> dict:
    """A torch state dict from a zip's ``member``, with ``torch.load(weights_only=True)``."""
    import torch

    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            blob = _zip_member(zf, member, path, MAX_WEIGHTS_BYTES)
    except KeyError as err:
        raise CheckpointError(f"model file {str(path)!r} has no {member!r} entry") from err
    try:
        state = torch.load(io.BytesIO(blob), map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as err:
        raise IntegrityError(f"model file {str(path)!r}: not loaded: its {member!r} holds objects other than"
                             f" tensors ({str(err).splitlines()[0][:160]}); restore it from the run that"
                             " wrote it") from None
    except Exception as err:  # noqa: BLE001  truncated or not a torch file
        raise CheckpointError(f"model file {str(path)!r} could not be loaded: {member!r}: {type(err).__name__}:"
                              f" {str(err)[:200]}") from err
    if not isinstance(state, dict):
        raise CheckpointError(f"model file {str(path)!r}: {member!r} holds a {type(state).__name__},"
                              " not a state dict")
    return state


def _has_member(path: Path, name: str) -> bool:
    with zipfile.ZipFile(path) as zf:
        return name in zf.namelist()


@dataclass
class SafeModel:
    """The policy of a stable-baselines3 PPO zip, built as ``PPO.load`` builds it (saved spaces and
    policy keywords, saved weights) without unpickling anything outside ``ALLOWED``. ``predict`` is
    ``PPO.predict``'s: the same ``policy.predict``."""
    policy: object
    observation_space: object
    action_space: object
    num_timesteps: int
    seed: int | None
    path: Path

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = False):
        return self.policy.predict(observation, state, episode_start, deterministic)


def load_sb3_model(path: str | Path) -> SafeModel:
    """The policy of the PPO zip at ``path`` (see ``SafeModel``). Like ``PPO.load``, it sets the
    python, numpy and torch seeds to the model's saved seed before building the policy (so what
    runs after it draws the same numbers as after ``PPO.load``)."""
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.utils import set_random_seed

    path = Path(path)
    data = check_sb3_zip(path)
    where = f"model file {str(path)!r}"
    policy_class = data.get("policy_class")
    if not (isinstance(policy_class, type) and issubclass(policy_class, ActorCriticPolicy)):
        raise CheckpointError(f"{where} could not be loaded: its policy class is {policy_class!r}, not a"
                              " stable-baselines3 ActorCriticPolicy (is it a PPO model?)")
    obs_space, act_space = data.get("observation_space"), data.get("action_space")
    import gymnasium as gym
    for name, space in (("observation_space", obs_space), ("action_space", act_space)):
        if not isinstance(space, gym.spaces.Space):
            raise CheckpointError(f"{where} could not be loaded: its {name} is {type(space).__name__}, not a"
                                  " gymnasium space")
    kwargs = data.get("policy_kwargs") or {}
    if not isinstance(kwargs, dict):
        raise CheckpointError(f"{where} could not be loaded: its policy_kwargs are a {type(kwargs).__name__}")
    kwargs = {k: v for k, v in kwargs.items() if k != "device"}
    arch = kwargs.get("net_arch")
    if arch and isinstance(arch, list) and isinstance(arch[0], dict):       # SB3 < 1.8's layout, as PPO.load
        kwargs["net_arch"] = arch[0]
    seed = data.get("seed")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool)):
        raise CheckpointError(f"{where} could not be loaded: its seed is {seed!r}, not an integer")
    state = load_state_dict(path)
    # read before the policy is built: an IntegrityError here stays one (not a build failure)
    optimizer_state = (load_state_dict(path, "policy.optimizer.pth")
                       if _has_member(path, "policy.optimizer.pth") else None)
    try:
        if seed is not None:
            set_random_seed(seed)
            act_space.seed(seed)
        policy = policy_class(obs_space, act_space, lambda _: 0.0, use_sde=bool(data.get("use_sde", False)),
                              **kwargs)
        policy.load_state_dict(state)
        if optimizer_state is not None:                  # PPO.load restores the optimizer's moments too
            policy.optimizer.load_state_dict(optimizer_state)
    except (TypeError, ValueError, RuntimeError, KeyError) as err:
        raise CheckpointError(f"{where} could not be loaded: {type(err).__name__}: {str(err)[:300]}") from err
    policy.set_training_mode(False)
    timesteps = data.get("num_timesteps", 0)
    return SafeModel(policy, obs_space, act_space, timesteps if isinstance(timesteps, int) else 0, seed, path)


# ---------------------------------------------------------------- VecNormalize statistics
def _shadowing(obj) -> list[str]:
    """Fields of ``obj`` that would replace a method of its class (or are dunder names)."""
    cls = type(obj)
    return sorted(str(k) for k in vars(obj)
                  if not isinstance(k, str) or k.startswith("__") or callable(getattr(cls, k, None)))


def load_vecnormalize(path: str | Path):
    """A VecNormalize object from ``path`` by ``restricted_loads``, its fields checked (no field
    replaces a method of it or of its RunningMeanStd; observation statistics are finite float
    vectors of one shape)."""
    from stable_baselines3.common.running_mean_std import RunningMeanStd
    from stable_baselines3.common.vec_env import VecNormalize

    path = Path(path)
    what = f"VecNormalize statistics {str(path)!r}"
    if path.is_dir():
        raise CheckpointError(f"{what} is a directory, not a file")
    try:
        size = path.stat().st_size
        if size > MAX_PICKLE_BYTES:
            raise CheckpointError(f"{what} are {size} bytes, more than the {MAX_PICKLE_BYTES} such a file holds")
        data = path.read_bytes()
    except FileNotFoundError as err:
        raise CheckpointError(f"{what} do not exist") from err
    obj = restricted_loads(data, what)
    if not isinstance(obj, VecNormalize):
        raise CheckpointError(f"{what} hold a {type(obj).__name__}, not a stable_baselines3 VecNormalize")
    rms = getattr(obj, "obs_rms", None)
    for part in (obj, rms, getattr(obj, "ret_rms", None)):
        extra = _shadowing(part) if isinstance(part, (VecNormalize, RunningMeanStd)) else []
        if extra:
            raise IntegrityError(f"{what}: not loaded: they set {', '.join(extra[:5])} of a"
                                 f" {type(part).__name__}, replacing its methods, which a VecNormalize file never"
                                 " does; restore the file from the run that wrote it")
    if isinstance(rms, RunningMeanStd):          # a dict of them for Dict observations: not terrainrun's
        _check_stats(np.asarray(getattr(rms, "mean", None)), np.asarray(getattr(rms, "var", None)), what)
    return obj


def _check_stats(mean, var, what: str) -> None:
    if mean.dtype.kind != "f" or var.dtype.kind != "f" or mean.ndim != 1 or mean.shape != var.shape:
        raise CheckpointError(f"{what}: observation statistics are not two float vectors of one length"
                              f" (mean {mean.dtype} {mean.shape}, var {var.dtype} {var.shape})")
    if not (np.isfinite(mean).all() and np.isfinite(var).all() and (var >= 0).all()):
        raise CheckpointError(f"{what}: observation statistics are not finite (or a variance is negative)")


def normalization_record(vn, source: Path | None = None) -> dict:
    """``normalization.json``'s content: what ``Agent.normalize`` needs from a VecNormalize, and the
    sha256 of the vecnormalize.pkl it was taken from."""
    rms = vn.obs_rms
    return {"format": NORMALIZATION_FORMAT,
            "source": source.name if source else None,
            "source_sha256": sha256_file(source) if source else None,
            "norm_obs": bool(vn.norm_obs), "clip_obs": float(vn.clip_obs), "epsilon": float(vn.epsilon),
            "obs_count": float(rms.count),
            "obs_mean": [float(v) for v in np.asarray(rms.mean, dtype=np.float64)],
            "obs_var": [float(v) for v in np.asarray(rms.var, dtype=np.float64)]}


def write_normalization(agent_dir: str | Path, vn=None) -> Path:
    """Write ``<agent_dir>/normalization.json`` from its vecnormalize.pkl (or from ``vn``, that
    file's statistics); returns its path."""
    agent_dir = Path(agent_dir)
    source = agent_dir / "vecnormalize.pkl"
    vn = vn if vn is not None else load_vecnormalize(source)
    path = agent_dir / NORMALIZATION
    atomic_write_json(path, normalization_record(vn, source))
    return path


@dataclass
class Normalization:
    mean: np.ndarray
    var: np.ndarray
    count: float
    norm_obs: bool
    clip_obs: float
    epsilon: float


def read_normalization(path: str | Path, pickle_path: Path | None = None) -> Normalization:
    """``normalization.json`` checked field by field; when ``pickle_path`` exists it must be the
    vecnormalize.pkl the file was written from (its recorded sha256)."""
    path = Path(path)
    try:
        rec = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as err:
        raise CheckpointError(f"{str(path)!r} is not readable JSON ({type(err).__name__}: {str(err)[:200]});"
                              " rewrite it from vecnormalize.pkl (terrainrun.training.safeload.write_normalization)"
                              " or re-ship the agent") from err

    def bad(what: str):
        return CheckpointError(f"{str(path)!r}: {what}; rewrite it from vecnormalize.pkl"
                               " (terrainrun.training.safeload.write_normalization) or re-ship the agent")

    if not isinstance(rec, dict) or rec.get("format") != NORMALIZATION_FORMAT:
        raise bad(f"expected a mapping with format {NORMALIZATION_FORMAT!r}")
    if not isinstance(rec.get("norm_obs"), bool):
        raise bad(f"key 'norm_obs' has value {rec.get('norm_obs')!r:.40}; allowed: true or false")
    for key in ("clip_obs", "epsilon", "obs_count"):
        if not is_finite_number(rec.get(key)) or rec[key] <= 0:
            raise bad(f"key {key!r} has value {rec.get(key)!r:.40}; allowed: a finite number > 0")
    vectors = {}
    for key in ("obs_mean", "obs_var"):
        v = rec.get(key)
        if not isinstance(v, list) or not v or not all(is_finite_number(x) for x in v):
            raise bad(f"key {key!r} is not a non-empty list of finite numbers")
        vectors[key] = np.asarray(v, dtype=np.float64)
    if vectors["obs_mean"].shape != vectors["obs_var"].shape or (vectors["obs_var"] < 0).any():
        raise bad("obs_mean and obs_var differ in length, or a variance is negative")
    if pickle_path is not None and Path(pickle_path).is_file():
        recorded = rec.get("source_sha256")
        actual = sha256_file(pickle_path)
        if recorded != actual:
            raise IntegrityError(f"{str(path)!r} was written from another {Path(pickle_path).name} (sha256"
                                 f" {str(recorded)[:16]}..., the file beside it has {actual[:16]}...): the agent's"
                                 " files do not belong together; re-ship the agent, or delete"
                                 f" {path.name} to use {Path(pickle_path).name}")
    return Normalization(vectors["obs_mean"], vectors["obs_var"], float(rec["obs_count"]), rec["norm_obs"],
                         float(rec["clip_obs"]), float(rec["epsilon"]))
