"""terrainrun sweep: config validation, the job grid, and two tiny jobs on a local Ray."""
from pathlib import Path

import pytest

from terrainrun.experiments import sweep as S

# The agents in agents/ were trained on the v0 foot; these run an agent, so they wait for the
# v1 agents (trained on the strut-spring foot) rather than run a v0 policy on v1 physics.
NEEDS_V1_AGENT = pytest.mark.skipif(
    not (Path(__file__).resolve().parents[1] / "agents" / "LizardGranular-v5").is_dir(),
    reason="no agents/LizardGranular-v5 in this checkout")


def test_grid_is_the_product_of_its_axes():
    cfg = S.validate_sweep({"agent": "agents/LizardGranular-v5", "terrains": ["solid", "granular"],
                            "individuals": [0, 1, 2], "seeds": [0, 1],
                            "morphology": {"hind_foot_area_m2": [0.5, 1.0], "tendon_stiffness_N_per_m": [1.0, 2.0]}})
    jobs = S.expand_jobs(cfg)
    assert len(jobs) == 2 * 3 * 2 * 2 * 2
    assert len({(j["terrain"], j["individual"], j["seed"], tuple(sorted(j["morphology_factors"].items())))
                for j in jobs}) == len(jobs)


@pytest.mark.parametrize("raw, key", [
    ({"agent": "a", "terrain": ["solid"]}, "terrain"),             # unknown key (typo)
    ({"agent": "a", "terrains": ["ice"]}, "terrains"),
    ({"agent": "a", "individuals": [-1]}, "individuals"),
    ({"agent": "a", "morphology": {"foot_size": [1.0]}}, "foot_size"),
    ({"agent": "a", "morphology": {"hind_foot_area_m2": [0.0]}}, "hind_foot_area_m2"),
    ({"kind": "evaluate"}, "agent"),
    ({"kind": "search", "agent": "a"}, "kind"),
])
def test_bad_sweep_config_names_the_key(raw, key):
    with pytest.raises(ValueError, match=key):
        S.validate_sweep(raw)


def test_job_scales_the_individuals_morphology():
    from terrainrun.model.morphology import sample_individuals
    job = S.expand_jobs(S.validate_sweep({"agent": "a", "individuals": [2],
                                          "morphology": {"hind_foot_area_m2": [2.0]}}))[0]
    ind = sample_individuals(3, seed=0)[2]
    assert S._morphology(job).hind_foot_area_m2 == pytest.approx(2 * ind.hind_foot_area_m2)
    assert S._morphology(job).svl_m == ind.svl_m


@NEEDS_V1_AGENT
def test_two_tiny_jobs_on_local_ray(tmp_path):
    pytest.importorskip("ray", reason="Ray is the optional extra terrainrun[ray] (part of [dev])")
    from terrainrun.cli.main import main
    rc = main(["sweep", "--config", "configs/sweep/tiny.yaml", "--num-cpus", "2", "--out", str(tmp_path)])
    assert rc == 0
    import pandas as pd
    df = pd.read_csv(tmp_path / "tiny.csv")
    assert sorted(df["terrain"]) == ["granular", "solid"]
    assert df["simulated_s"].gt(0).all() and df["forward_speed_m_per_s"].notna().all()
    assert (tmp_path / "tiny.md").read_text().startswith("# Sweep tiny")
