"""Every writing command checks its output path before any work, every numeric option is finite
and in range, and OS errors reach the user as one line naming the path (exit status 2)."""
import pytest

from terrainrun.cli.main import main
from terrainrun.envs.registration import ENV_IDS
from terrainrun.outputs import OutputPathError, check_output_dir, check_output_file


@pytest.fixture
def a_file(tmp_path):
    f = tmp_path / "a_file"
    f.write_text("x")
    return f


def _fails(argv, capsys, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1, err
    return err


@pytest.mark.parametrize("argv", [
    ["report", "--out", "{f}"],
    ["experiment", "foot-area", "--agent", "none", "--out", "{f}"],
    ["evaluate", "--ship", "{d}", "--out", "{f}"],
    ["train", "--n-timesteps", "10", "--out", "{f}"],
    ["sweep", "--config", "configs/sweep/tiny.yaml", "--out", "{f}"],
])
def test_out_that_is_a_file_fails_before_any_work(argv, a_file, tmp_path, capsys, monkeypatch):
    import terrainrun.experiments.sweep as S
    monkeypatch.setattr(S, "check_sweep_inputs", lambda cfg, where="": None)
    argv = [a.format(f=a_file, d=tmp_path) for a in argv]
    if argv[0] == "evaluate":                       # ship needs a run directory to get that far
        import yaml
        (tmp_path / "config.yaml").write_text(yaml.safe_dump({next(iter(ENV_IDS)): {"n_timesteps": 1}, "seed": 0}))
    _fails(argv, capsys, "exists and is not a directory")


def test_file_outputs_are_checked_before_any_work(tmp_path, capsys):
    _fails(["gait-search", "--terrain", "solid", "--out", str(tmp_path)], capsys,
           "is a directory; allowed: a file path")
    _fails(["gait-search", "--terrain", "solid", "--out", str(tmp_path / "g.txt")], capsys, "allowed: .json")


def test_output_path_helpers(tmp_path, a_file):
    assert not check_output_dir(tmp_path / "new" / "dir").exists()      # checked, nothing created
    with pytest.raises(OutputPathError, match="a_file' exists and is not a directory"):
        check_output_dir(a_file / "sub" / "deeper")
    with pytest.raises(OutputPathError, match="is a directory"):
        check_output_file(tmp_path)
    with pytest.raises(OutputPathError, match="a_file' exists and is not a directory"):
        check_output_file(a_file / "x.gif")
    check_output_file(tmp_path / "d" / "x.gif", "--video", (".gif",))
    assert not [p for p in tmp_path.rglob(".terrainrun-write-probe-*")]       # the probe is removed


@pytest.mark.parametrize("argv, fragment", [
    (["train", "--n-timesteps", "inf"], "--n-timesteps has value inf"),
    (["train", "--n-timesteps", "-5"], "--n-timesteps has value -5.0"),
    (["train", "--seed", "-1"], "--seed has value -1"),
    (["train", "--n-envs", "0"], "--n-envs has value 0"),
    (["rollout", "--seconds", "inf"], "--seconds has value inf"),
    (["rollout", "--seconds", "nan"], "--seconds has value nan"),
    (["gait-search", "--terrain", "solid", "--out", "g.json", "--duration-s", "0"], "--duration-s has value 0.0"),
    (["gait-search", "--terrain", "solid", "--out", "g.json", "--popsize", "0"], "--popsize has value 0"),
    (["gait-search", "--terrain", "solid", "--out", "g.json", "--sigma0", "-1"], "--sigma0 has value -1.0"),
    (["gait-search", "--terrain", "solid", "--out", "g.json", "--action-noise-std", "inf"], "--action-noise-std"),
    (["bench", "--ppo-timesteps", "-5"], "--ppo-timesteps has value -5; allowed: an integer in [512"),
    (["bench", "--rounds", "0"], "--rounds has value 0"),
    (["evaluate", "x", "--seconds", "inf"], "--seconds has value inf"),
    (["evaluate", "x", "--episodes", "0"], "--episodes has value 0"),
    (["evaluate", "x", "--size-correlation", "1"],
     "--size-correlation has value 1.0; allowed: a finite number in [0, 1)"),
    (["evaluate", "x", "--size-correlation", "nan"], "--size-correlation has value nan"),
    (["play", "x", "--seconds", "1e9"], "--seconds has value 1000000000.0"),
    (["report", "--warmup", "inf"], "--warmup has value inf"),
    (["report", "--individuals", "0"], "--individuals has value 0"),
    (["report", "--transition-seconds", "0"], "--transition-seconds has value 0.0"),
    (["experiment", "foot-area", "--factors", "1", "-1"], "--factors has value -1.0"),
    (["experiment", "foot-area", "--seconds", "inf"], "--seconds has value inf"),
    (["sweep", "--config", "configs/sweep/tiny.yaml", "--num-cpus", "0"], "--num-cpus has value 0"),
    (["distill", "--iterations", "0"], "--iterations has value 0"),
    (["distill", "--episodes", "-1"], "--episodes has value -1"),
    (["distill", "--seed", "-1"], "--seed has value -1"),
])
def test_numeric_options_are_finite_and_in_range(argv, fragment, capsys):
    _fails(argv, capsys, fragment)


def test_distill_names_a_teacher_of_the_wrong_terrain(tmp_path, capsys):
    _fails(["distill", "--solid", "agents/LizardGranular-v5", "--out", str(tmp_path)], capsys,
           "--solid 'agents/LizardGranular-v5' is an agent of terrainrun/LizardGranular-v5")
    assert not (tmp_path / "distill").exists()          # nothing written


def test_tiny_rollout_runs_at_least_one_step(capsys):
    assert main(["rollout", "--env", next(iter(ENV_IDS)), "--seconds", "1e-9", "--json"]) == 0
    assert '"simulated_s": 0.005' in capsys.readouterr().out


def test_os_error_is_one_line_naming_the_path(tmp_path, capsys):
    (tmp_path / "agents" / "A").mkdir(parents=True)
    (tmp_path / "agents" / "A" / "model.zip").write_bytes(b"x")
    (tmp_path / "agents" / "SHA256SUMS").mkdir()           # cannot be replaced by a file
    err = _fails(["manifest", str(tmp_path / "agents")], capsys, "Is a directory")
    assert "SHA256SUMS" in err


def test_fall_rate_interval_is_wilson_and_wide_for_five_episodes():
    from terrainrun.analysis.evaluation import fall_rate_ci95

    lo, hi = fall_rate_ci95(0, 5)
    assert lo == 0.0 and hi == pytest.approx(0.4345, abs=1e-4)     # z^2 / (n + z^2), z = 1.96
    lo, hi = fall_rate_ci95(7, 100)
    assert lo < 0.07 < hi and hi - lo < 0.11


def _options_classes():
    from terrainrun.analysis.evaluation import EvaluateOptions
    from terrainrun.experiments.agent_report import ReportOptions
    from terrainrun.experiments.morphology import ExperimentOptions

    return {"report": (ReportOptions, {}), "evaluate": (EvaluateOptions, {}),
            "experiment foot-area": (ExperimentOptions, {"name": "foot-area"})}


@pytest.mark.parametrize("command", ["report", "evaluate", "experiment foot-area"])
def test_the_library_options_default_to_the_command_lines_defaults(command):
    """A command builds its options dataclass from its arguments; with no option given that is the
    dataclass's own defaults, so the library called directly does what the command does."""
    from terrainrun.cli.checks import options_from_args
    from terrainrun.cli.main import build_parser

    cls, required = _options_classes()[command]
    assert options_from_args(cls, build_parser().parse_args(command.split())) == cls(**required)


@pytest.mark.parametrize("command, values, message", [
    ("report", {"individuals": 0}, "--individuals has value 0; allowed: an integer in [1, 1000]"),
    ("report", {"transition_order": "sideways"},
     "--transition-order has value 'sideways'; allowed: solid_to_granular, granular_to_solid"),
    ("evaluate", {"seconds": float("inf")}, "--seconds has value inf; allowed: a finite number in (0, 3600] s"),
    ("experiment foot-area", {"factors": [1.0, -2.0]},
     "--factors has value -2.0; allowed: a finite number in (0, 1000]"),
])
def test_the_library_options_refuse_what_the_command_refuses(command, values, message):
    from terrainrun.config import ConfigError

    cls, required = _options_classes()[command]
    with pytest.raises(ConfigError) as err:
        cls(**required, **values)
    assert str(err.value) == message


def test_distill_takes_teachers_of_the_students_version(tmp_path, capsys):
    """v6's student (muscles, 91 observations) cannot learn from v5's shipped teachers (the defaults)."""
    _fails(["distill", "--env", "terrainrun/LizardMultiTerrain-v6", "--out", str(tmp_path)], capsys,
           "--solid 'agents/LizardSolid-v5' is an agent of terrainrun/LizardSolid-v5; allowed: an agent of"
           " terrainrun/LizardSolid-v6 (the version of --env terrainrun/LizardMultiTerrain-v6)")
    assert not (tmp_path / "distill").exists()
