# ruff: noqa: F811  (the fixtures of test_pickles, imported, are the tests' arguments)
"""Pickle and ship cases beyond test_pickles' files and failures:
protocol 0-5 pickles (payloads refused, plain data loaded), a pickle that sets attributes of a
function it names or runs a class's __init__ through copyreg._reconstructor, payloads in the
optimizer's and pytorch_variables' .pth, and a ship interrupted between its renames (an exception
or a real SIGINT), onto a symlinked agent directory, or whose old agent cannot be deleted."""
from __future__ import annotations

import io
import json
import os
import pickle
import shutil
import signal
import struct
from pathlib import Path

import numpy as np
import pytest
from test_pickles import (  # noqa: F401  (fixtures)
    QUIET,
    _leftovers,
    _Payload,
    _snapshot,
    _zip_with,
    agents,
    finished_run,
    loose_agent,
    marker,
    run,
)

from terrainrun.training.checkpoints import IntegrityError


def _x(text: str) -> bytes:
    data = text.encode()
    return b"X" + struct.pack("<I", len(data)) + data


@pytest.mark.parametrize("protocol", range(6))
def test_every_protocol_refuses_a_payload_and_loads_plain_data(protocol, marker):
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    from terrainrun.training.safeload import restricted_loads

    with pytest.raises(IntegrityError, match="not loaded"):
        restricted_loads(pickle.dumps({"a": [1, {"b": (_Payload(marker),)}]}, protocol=protocol), "x.pkl")
    assert not marker.exists()
    rms = RunningMeanStd(shape=(3,))
    rms.mean = np.arange(3.0)
    got = restricted_loads(pickle.dumps({"r": rms, "s": {1}, "b": b"ab", "e": b""}, protocol=protocol), "x.pkl")
    assert got["r"].mean.tolist() == [0.0, 1.0, 2.0] and got["s"] == {1} and got["b"] == b"ab"


def test_a_pickle_cannot_change_a_function_it_names_or_run_an_init():
    import numpy.random._pickle as rp

    from terrainrun.training.safeload import restricted_loads

    defaults = rp.__bit_generator_ctor.__defaults__
    sets_defaults = (b"\x80\x02cnumpy.random._pickle\n__bit_generator_ctor\nN}" + _x("__defaults__") + _x("PCG64")
                     + b"\x85s\x86b.")
    with pytest.raises(IntegrityError, match="it sets attributes of __bit_generator_ctor"):
        restricted_loads(sets_defaults, "x.pkl")
    assert rp.__bit_generator_ctor.__defaults__ == defaults
    runs_init = (b"\x80\x04ccopyreg\n_reconstructor\ncgymnasium.spaces.discrete\nDiscrete\n"
                 b"cgymnasium.spaces.discrete\nDiscrete\nK\x05\x87R.")
    with pytest.raises(IntegrityError, match="runs the __init__ of a class"):
        restricted_loads(runs_init, "x.pkl")


@pytest.mark.parametrize("member", ["policy.optimizer.pth", "pytorch_variables.pth"])
def test_a_payload_in_any_pth_member_is_an_integrity_error(loose_agent, marker, member):
    import torch

    from terrainrun.training.agents import inspect_agent, load_agent

    buf = io.BytesIO()
    torch.save({"state": _Payload(marker)}, buf)
    _zip_with(loose_agent / "model.zip", member, buf.getvalue())
    for load in (inspect_agent, load_agent):
        with pytest.raises(IntegrityError, match=rf"its '{member}' holds objects other than tensors"):
            load(loose_agent, **QUIET)
    assert not marker.exists()


def _rename_then(action):
    """os.rename that does the rename, then ``action()`` after the first one."""
    real, calls = os.rename, []

    def rename(src, dst):
        real(src, dst)
        calls.append(dst)
        if len(calls) == 1:
            action()
    return rename


def test_an_exception_right_after_a_rename_of_the_swap_puts_everything_back(run, agents, monkeypatch):
    import terrainrun.training.ship as E

    def interrupted():
        raise KeyboardInterrupt

    before = _snapshot(agents)
    monkeypatch.setattr(os, "rename", _rename_then(interrupted))
    with pytest.raises(KeyboardInterrupt):
        E._swap_in(*_staged(run, agents))
    monkeypatch.undo()
    shutil.rmtree(agents / ".staged")
    assert _snapshot(agents) == before and _leftovers(agents) == []


def _staged(run, agents):
    staged = agents / ".staged"
    shutil.copytree(agents / "LizardSolid-v5", staged)
    (staged / "config.yaml").write_text((staged / "config.yaml").read_text() + "\n")
    return staged, agents / "LizardSolid-v5"


def test_a_sigint_during_the_swap_waits_until_the_ship_is_done(run, agents, monkeypatch):
    from terrainrun.training.agents import load_agent
    from terrainrun.training.ship import ship

    monkeypatch.setattr(os, "rename", _rename_then(lambda: os.kill(os.getpid(), signal.SIGINT)))
    with pytest.raises(KeyboardInterrupt):
        ship(run, agents, "best", **QUIET)
    monkeypatch.undo()
    dest = agents / "LizardSolid-v5"
    assert json.loads((dest / "shipped.json").read_text())["which"] == "best"     # the whole new agent
    notices = []
    load_agent(dest, log=notices.append)                                         # with its manifest lines
    assert not any("SHA256SUMS" in n for n in notices) and _leftovers(agents) == []


def test_ship_onto_a_symlinked_agent_replaces_the_link_and_leaves_its_target(run, agents, tmp_path):
    from terrainrun.training.ship import ship

    real = tmp_path / "elsewhere"
    shutil.move(agents / "LizardSolid-v5", real)
    os.symlink(real, agents / "LizardSolid-v5")
    kept = _snapshot(real)
    dest = ship(run, agents, "best", **QUIET)
    assert not dest.is_symlink() and (dest / "model.zip").is_file()
    assert _snapshot(real) == kept and _leftovers(agents) == []


def test_an_old_agent_that_cannot_be_deleted_is_named(run, agents, monkeypatch, capsys):
    from terrainrun.training.ship import ship

    real = shutil.rmtree

    def refuses(path, *args, **kwargs):
        if ".old-" in str(path):
            raise PermissionError(13, "Permission denied", str(path))
        return real(path, *args, **kwargs)

    monkeypatch.setattr(shutil, "rmtree", refuses)
    ship(run, agents, "best", **QUIET)
    err = capsys.readouterr().err
    assert "shipped, but the replaced agent could not be deleted" in err and _leftovers(agents)[0] in err


@pytest.mark.parametrize("key, value", [("clip_obs", 10**400), ("obs_count", True), ("epsilon", "1e-8")])
def test_normalization_json_with_a_number_no_float_holds_is_a_clear_error(tmp_path, key, value):
    """A 400-digit integer in normalization.json (math.isfinite raises OverflowError on it), a
    boolean or text for a number: one CheckpointError naming the key, never a traceback."""
    from terrainrun.training.checkpoints import CheckpointError
    from terrainrun.training.safeload import read_normalization

    src = json.loads((Path(__file__).resolve().parents[1] / "agents" / "LizardSolid-v5" /
                      "normalization.json").read_text())
    path = tmp_path / "normalization.json"
    path.write_text(json.dumps({**src, key: value}))
    with pytest.raises(CheckpointError, match=f"key '{key}' has value"):
        read_normalization(path)
