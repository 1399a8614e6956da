"""The paper's own experiments on the project's physics (``terrainrun validate``), reduced to
run in seconds. Expected values come from the paper (li2012.json) or its closed forms."""
import json
import math
from functools import partial

import gymnasium as gym
import numpy as np
import pytest

import terrainrun  # noqa: F401  (registers the environments)
import terrainrun.validation as V
from terrainrun.cli.main import main
from terrainrun.model.morphology import Morphology
from terrainrun.physics.tendon import eta_for_resilience
from terrainrun.reference import load_li2012
from terrainrun.validation.foot_rotation import run_foot_rotation
from terrainrun.validation.hydrostatic import run_hydrostatic
from terrainrun.validation.plate import run_plate
from terrainrun.validation.tendon_geometry import run_tendon
from terrainrun.validation.workloop import run_workloop
from terrainrun.validation.workloop_rig import (
    PRESS_CLEARANCE_M,
    PassiveFootRig,
    relaxed_muscle_stiffness_N_per_m,
    series_stiffness_N_per_m,
)

REF = load_li2012()
TEN = REF["tendon_model"]
K_TENDON = TEN["tendon_stiffness_hyperextension_N_per_m"]            # 4.4e3 N/m
K_ANKLE_ANESTHETIZED = TEN["ankle_torsional_stiffness_anesthetized_Nm_per_rad"]   # ~1e-3 Nm/rad
K_ANKLE_RUNNING = TEN["ankle_torsional_stiffness_running_Nm_per_rad"]             # 12e-3 Nm/rad
R_ANKLE = REF["anatomy"]["joint_radius_mm"]["ankle"] * 1e-3                       # 1.25 mm
G = 9.81
# reduced work-loop grid: the default grid's extreme depths, two speeds (4x); 3 of the 4 presses are filmable
WORKLOOP_FAST = dict(press_depths_m=(1.5e-3, 4.5e-3), press_speeds_m_per_s=(0.01, 0.04))


@pytest.mark.parametrize("length_m, width_m, alpha", [(0.076, 0.025, 3.5e5), (0.038, 0.025, 1.0e5),
                                                      (0.02, 0.01, 8.0e5)])
def test_plate_fit_recovers_alpha_and_extraction_is_negligible(length_m, width_m, alpha):
    r = run_plate(lengths_m=(length_m,), width_m=width_m, alpha_N_per_m3=alpha, dt_s=5e-3)
    assert r["fitted_alpha_N_per_m3"] == pytest.approx(alpha, rel=0.02)
    assert r["area_m2"] == pytest.approx(length_m * width_m)
    assert r["r_squared"] > 0.99
    peak = r["max_penetration_force_N"]
    assert peak == pytest.approx(alpha * 0.076 * length_m * width_m, rel=0.02)   # Eqn 1 at 7.6 cm
    assert r["max_extraction_force_N"] < 0.05 * peak
    assert r["max_extraction_force_after_unloading_N"] < 0.05 * peak
    assert math.isfinite(r["unloading_length_m"]) and r["force_at_extraction_start_N"] > 0


def test_plate_default_runs_both_paper_plates():
    r = run_plate(dt_s=5e-3)
    assert [p["plate"] for p in r["plates"]] == ["A1", "A2"]
    assert [p["area_m2"] for p in r["plates"]] == pytest.approx([7.6 * 2.5e-4, 3.8 * 2.5e-4])
    for key in ("fitted_alpha_N_per_m3", "area_m2", "max_penetration_force_N", "max_extraction_force_N",
                "r_squared", "unloading_length_m"):
        assert key in r


def test_relaxed_muscle_stiffness_follows_from_the_papers_numbers():
    # k_eff r_A^2 = 1e-3 Nm/rad with k_eff = k k_m / (k + k_m)
    k_eff = K_ANKLE_ANESTHETIZED / R_ANKLE ** 2                  # 640 N/m
    k_m = K_TENDON * k_eff / (K_TENDON - k_eff)                   # 749 N/m
    assert k_eff == pytest.approx(640.0) and k_m == pytest.approx(748.94, rel=1e-4)
    assert relaxed_muscle_stiffness_N_per_m() == pytest.approx(k_m, rel=1e-12)
    assert series_stiffness_N_per_m(K_TENDON, k_m) * R_ANKLE ** 2 == pytest.approx(K_ANKLE_ANESTHETIZED)
    assert series_stiffness_N_per_m(K_TENDON, math.inf) == K_TENDON
    # derived from the morphology, not a constant: a 1.5 mm ankle radius needs a softer muscle
    morph = Morphology().replace(ankle_radius_m=1.5e-3)
    k_eff2 = K_ANKLE_ANESTHETIZED / 1.5e-3 ** 2
    assert relaxed_muscle_stiffness_N_per_m(morph) == pytest.approx(K_TENDON * k_eff2 / (K_TENDON - k_eff2))
    with pytest.raises(ValueError, match="ankle_stiffness_Nm_per_rad"):   # stiffer than the tendon alone
        relaxed_muscle_stiffness_N_per_m(ankle_stiffness_Nm_per_rad=K_TENDON * R_ANKLE ** 2)


def test_relaxed_muscle_only_in_the_rig_and_resilience_calibration_unchanged():
    rig = PassiveFootRig()
    eta = eta_for_resilience(TEN["hind_limb_resilience"][0])
    # loading stiffness (spring + slider) of the series system: the anesthetized ankle's
    k_eff = K_ANKLE_ANESTHETIZED / R_ANKLE ** 2
    k_el = k_eff / (1 + eta)
    assert rig.model.tendon_stiffness[rig.sim.tendons["tendon_id"]] == pytest.approx([k_el, k_el])
    assert rig.sim.params[0]["tendon_spring_N_per_m"] == pytest.approx(k_el)
    assert rig.sim.params[0]["tendon_eta"] == pytest.approx(eta)
    iso = PassiveFootRig(muscle_stiffness_N_per_m=math.inf)
    k_iso = K_TENDON / (1 + eta)
    assert iso.model.tendon_stiffness[iso.sim.tendons["tendon_id"]] == pytest.approx([k_iso, k_iso])
    # the running model keeps the isometric (activated) strut
    env = gym.make("terrainrun/LizardSolid-v5").unwrapped
    env.reset(seed=0)
    assert env.sim.model.tendon_stiffness[env.sim.tendons["tendon_id"]] == pytest.approx([k_iso, k_iso])
    assert env.sim.params[0]["tendon_spring_N_per_m"] == pytest.approx(k_iso)
    env.close()


@pytest.fixture(scope="module")
def workloop():
    return run_workloop()      # the default grid (15 trials, 9 of them filmable at 250 frame/s; ~4 s)


def test_workloop_resilience_and_passive_stiffness_are_the_papers(workloop):
    r = workloop
    assert r["n_trials_total"] == 15 and len(r["trials"]) == 15
    filmed = [tr for tr in r["trials"] if tr["resolvable_at_paper_frame_rate"]]
    assert r["n_trials"] == len(filmed) >= 2 and r["fast_presses"]["n_trials"] == 15 - len(filmed)
    for tr in r["trials"]:    # filmable = loading (first contact -> largest displacement) >= 20 frames
        assert tr["resolvable_at_paper_frame_rate"] == (tr["loading_time_s"] * 250.0 >= 20)
        # raised-cosine press over clearance + depth at this mean speed, contact at the clearance;
        # a quasi-static (filmable) press displaces the foot most at the turn (a fast one can peak
        # earlier while the toes ring)
        travel = PRESS_CLEARANCE_M + tr["press_depth_m"]
        t_turn = travel / tr["press_speed_m_per_s"]
        t_contact = t_turn / math.pi * math.acos(1 - 2 * PRESS_CLEARANCE_M / travel)
        if tr["resolvable_at_paper_frame_rate"]:
            assert tr["loading_time_s"] == pytest.approx(t_turn - t_contact, rel=0.1)
        assert tr["loading_time_s"] <= (t_turn - t_contact) * 1.1
    for tr in r["trials"]:
        for key in ("max_torque_Nm", "max_angular_displacement_rad", "loading_rate", "resilience"):
            assert math.isfinite(tr[key])
        assert tr["max_torque_Nm"] > 0 and tr["max_angular_displacement_rad"] > 0
    assert r["resilience_mean"] == pytest.approx(TEN["hind_limb_resilience"][0], abs=0.05)
    # anesthetized ankle ~1e-3 Nm/rad, an order of magnitude below the running 12e-3 (Appendix)
    k = r["ankle_stiffness_Nm_per_rad"]
    assert K_ANKLE_ANESTHETIZED / math.sqrt(12) <= k <= K_ANKLE_ANESTHETIZED * math.sqrt(12)
    assert r["series_ankle_stiffness_Nm_per_rad"] == pytest.approx(K_ANKLE_ANESTHETIZED)


def test_workloop_tendon_itself_has_the_calibrated_resilience(workloop):
    # the tendon's own tension-stretch loop inside the rig (slider calibrated to R = 0.44)
    assert np.mean([t["tendon_resilience"] for t in workloop["trials"]]) == pytest.approx(0.44, abs=0.05)


@pytest.mark.parametrize("key", ["max_torque_Nm", "max_angular_displacement_rad"])
def test_workloop_resilience_independent_of_load(workloop, key):
    # paper: no dependence on maximal torque (P = 0.47) or displacement (P = 0.90)
    assert abs(workloop["trends"][key]["delta_R_over_range"]) < 0.05


def test_workloop_resilience_independent_of_loading_rate(workloop):
    # paper: no dependence on average loading rate (P = 0.29), over the presses it could film
    rates = [tr["loading_rate"] for tr in workloop["trials"] if tr["resolvable_at_paper_frame_rate"]]
    assert max(rates) / min(rates) > 5          # a real range of loading rates is tested
    assert abs(workloop["trends"]["loading_rate"]["delta_R_over_range"]) < 0.05


def test_workloop_resilience_independent_of_loading_rate_over_every_press(workloop):
    # every press the rig makes, the fast ones included (16x in mean press speed)
    rates = [tr["loading_rate"] for tr in workloop["trials"]]
    assert len(rates) == 15 and max(rates) / min(rates) > 10
    assert abs(workloop["fast_presses"]["trends_all_trials"]["loading_rate"]["delta_R_over_range"]) <= 0.06


def test_workloop_fast_presses_reported_apart_and_slow_presses_keep_the_tendon_calibration(workloop):
    """Presses too fast to film are reported apart; in the slowest presses (quasi-static) the
    tendon's own loop has the calibrated R (at faster ones the ringing toes add small sub-loops)."""
    fast = [tr for tr in workloop["trials"] if not tr["resolvable_at_paper_frame_rate"]]
    assert fast and workloop["fast_presses"]["n_trials"] == len(fast)
    assert workloop["fast_presses"]["resilience_min"] == min(tr["resilience"] for tr in fast)
    slowest = min(tr["press_speed_m_per_s"] for tr in workloop["trials"])
    for tr in workloop["trials"]:
        if tr["press_speed_m_per_s"] == slowest:
            assert tr["tendon_resilience"] == pytest.approx(0.44, abs=0.01)


def test_workloop_grid_without_filmable_presses_is_rejected():
    with pytest.raises(ValueError, match="press_speeds_m_per_s.*frame/s"):
        run_workloop(press_depths_m=(1.5e-3,), press_speeds_m_per_s=(0.08, 0.04))


def test_isometric_strut_gives_the_running_not_the_anesthetized_stiffness():
    r = run_workloop(**WORKLOOP_FAST, muscle_stiffness_N_per_m=math.inf)
    k = r["ankle_stiffness_Nm_per_rad"]
    assert k > K_ANKLE_ANESTHETIZED * math.sqrt(12)         # fails the anesthetized check ...
    assert K_ANKLE_RUNNING / math.sqrt(12) <= k <= K_ANKLE_RUNNING * math.sqrt(12)   # ... like running


def _closed_forms(mass_kg, duty, alpha, area):
    fz_max = math.pi * mass_kg * G / (4 * duty)        # = 5 pi m g / 9 for D = 0.45
    z_max = 2 * fz_max / (alpha * area)
    return fz_max, z_max, 2.0 / 3.0 * fz_max * z_max


@pytest.mark.parametrize("mass_g, duty, alpha", [(11.0, 0.45, 3.5e5), (8.0, 0.5, 2.0e5)])
def test_foot_rotation_matches_the_appendix_closed_forms(mass_g, duty, alpha):
    r = run_foot_rotation(mass_kg=mass_g * 1e-3, duty_factor=duty, alpha_N_per_m3=alpha, n_steps=400)
    fz_max, z_max, e_sub = _closed_forms(mass_g * 1e-3, duty, alpha, 1e-4)
    assert r["F_z_max_N"] == pytest.approx(fz_max, rel=0.05)
    assert r["z_max_m"] == pytest.approx(z_max, rel=0.05)
    assert r["E_substrate_J"] == pytest.approx(e_sub, rel=0.05)
    assert r["sinusoid_r_squared"] > 0.99
    assert r["mean_F_z_over_stride_N"] == pytest.approx(0.5 * mass_g * 1e-3 * G, rel=1e-6)


def test_foot_rotation_paper_numbers_and_area_scaling():
    r = run_foot_rotation(n_steps=400)
    assert r["F_z_max_N"] == pytest.approx(5 * math.pi * 0.011 * G / 9, rel=0.05)
    assert r["omega_rad_per_s"] == pytest.approx(35.0, rel=0.05)
    assert r["z_max_m"] == pytest.approx(0.010, rel=0.1)   # printed 1.0 cm (one decimal)
    r2 = run_foot_rotation(foot_area_m2=2e-4, n_steps=400)
    assert r2["E_substrate_J"] / r["E_substrate_J"] == pytest.approx(0.5, rel=0.05)
    assert r["E_substrate_ratio_double_area"] == pytest.approx(0.5, rel=0.05)


def test_tendon_model_reproduces_the_midstance_estimate():
    r = run_tendon(n_poses=10)
    assert r["stiffness_N_per_m"] == pytest.approx(TEN["tendon_stiffness_hyperextension_N_per_m"], rel=0.05)
    assert r["max_tension_N"] == pytest.approx(TEN["max_tendon_tension_N"], rel=0.05)
    assert r["max_stretch_m"] == pytest.approx(TEN["max_tendon_deformation_mm"] * 1e-3, rel=0.05)
    assert r["max_stress_Pa"] == pytest.approx(TEN["max_tendon_stress_MPa"] * 1e6, rel=0.05)
    assert r["geometry_max_error_m"] < 1e-9
    assert r["slack_max_tension_N"] == 0.0


def test_hydrostatic_ratio():
    r = run_hydrostatic()
    gm = REF["granular_medium"]
    assert r["sand_to_water_force_ratio"] == pytest.approx(gm["alpha_N_per_m3"] / gm["water_rho_g_N_per_m3"],
                                                           rel=0.05)


FAST_EXPERIMENTS = {"plate": partial(run_plate, dt_s=5e-3), "workloop": partial(run_workloop, **WORKLOOP_FAST),
                    "foot_rotation": partial(run_foot_rotation, n_steps=400),
                    "tendon": partial(run_tendon, n_poses=10), "hydrostatic": run_hydrostatic}


def _fast_experiments(monkeypatch):
    for name, fn in FAST_EXPERIMENTS.items():
        monkeypatch.setitem(V.EXPERIMENTS, name, (fn, V.EXPERIMENTS[name][1]))


@pytest.mark.integration
def test_validate_all_json_has_every_key_and_the_checks_pass(monkeypatch, tmp_path, capsys):
    _fast_experiments(monkeypatch)
    assert main(["validate", "all", "--json", "--out", str(tmp_path)]) == 0
    doc = json.loads(capsys.readouterr().out)   # exactly one JSON object on stdout
    required = {
        "plate": ["fitted_alpha_N_per_m3", "area_m2", "max_penetration_force_N", "max_extraction_force_N",
                  "r_squared"],
        "workloop": ["resilience_mean", "resilience_sd", "n_trials", "trials"],
        "foot_rotation": ["F_z_max_N", "F_z_max_expected_N", "z_max_m", "E_substrate_J",
                          "E_substrate_expected_J", "sinusoid_r_squared"],
        "tendon": ["stiffness_N_per_m", "max_tension_N", "max_stretch_m", "max_stress_Pa",
                   "geometry_max_error_m"],
        "hydrostatic": ["sand_to_water_force_ratio"],
        "stance_foot": ["tendon_stretch_max_m", "tendon_tension_max_N", "E_storage_J",
                        "E_storage_fraction_of_E_touchdown", "E_return_J", "mp_angle_max_rad",
                        "pp_angle_max_rad", "max_limit_violation_rad"],
    }
    for name, keys in required.items():
        assert set(keys) <= set(doc["experiments"][name]), name
        assert "series" not in doc["experiments"][name]
    for tr in doc["experiments"]["workloop"]["trials"]:
        assert {"max_torque_Nm", "max_angular_displacement_rad", "loading_rate", "resilience"} <= set(tr)
    assert doc["n_checks"] == len(doc["rows"]) >= 20
    for row in doc["rows"]:
        assert {"check", "paper", "simulated", "tolerance", "pass", "paper_value", "paper_shown",
                "accepted"} <= set(row)
    # the checks that must pass; the trend rows (change of R across each range) are reported
    # whatever their outcome here, their full-grid outcome is tested above
    must_pass = [r for r in doc["rows"] if r["experiment"] in ("plate", "foot_rotation", "tendon", "hydrostatic")
                 or r["check"].startswith(("hind-limb resilience", "passive ankle torsional stiffness"))]
    assert len(must_pass) >= 19
    assert [r["check"] for r in must_pass if not r["pass"]] == []
    for name in ("validation.md", "validation.json", "plate.csv", "plate.png", "workloop.csv", "workloop.png",
                 "foot_rotation.png", "tendon.png", "hydrostatic.csv", "hydrostatic.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert json.loads((tmp_path / "validation.json").read_text())["rows"] == doc["rows"]
    assert "| check | paper | accepted | simulated | unit | result |" in (tmp_path / "validation.md").read_text()


@pytest.mark.integration
def test_validate_all_is_deterministic(monkeypatch, tmp_path, capsys):
    _fast_experiments(monkeypatch)
    docs = []
    for i in range(2):
        assert main(["validate", "all", "--json", "--out", str(tmp_path / str(i))]) == 0
        docs.append(capsys.readouterr().out)
    assert docs[0] == docs[1]
    assert (tmp_path / "0" / "validation.json").read_text() == (tmp_path / "1" / "validation.json").read_text()
    assert (tmp_path / "0" / "workloop.csv").read_text() == (tmp_path / "1" / "workloop.csv").read_text()


@pytest.mark.parametrize("argv, option, shown", [
    (["plate", "--width-cm", "0"], "--width-cm", "0.0"),
    (["plate", "--length-cm", "7.6", "-1"], "--length-cm", "-1.0"),
    (["workloop", "--press-speed", "-0.01"], "--press-speed", "-0.01"),
    (["workloop", "--muscle-stiffness", "-1"], "--muscle-stiffness", "-1.0"),
    (["foot-rotation", "--duty-factor", "1.5"], "--duty-factor", "1.5"),
    (["tendon", "--ground-force", "0"], "--ground-force", "0.0"),
    (["hydrostatic", "--rho-g=-1e4"], "--rho-g", "-10000.0"),
])
def test_bad_option_values_give_a_clear_error(argv, option, shown, capsys):
    assert main(["validate", *argv]) == 2
    err = capsys.readouterr().err
    assert f"{option} has value {shown}; allowed:" in err


def test_workloop_rejects_a_press_that_drives_the_ankle_into_the_plate():
    with pytest.raises(ValueError, match="press_depths_m"):
        run_workloop(press_depths_m=(0.02,), press_speeds_m_per_s=(0.08,))


def test_single_experiment_json_is_one_object(capsys):
    assert main(["validate", "hydrostatic", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["sand_to_water_force_ratio"] == pytest.approx(35.0, rel=0.05)
    assert all(row["pass"] for row in doc["checks"])


def test_tilted_plate_rft_model_follows_rft_and_paper_model_does_not():
    from terrainrun.validation.tilted_plate import run_tilted_plate
    res = run_tilted_plate(betas_deg=(-30.0, 0.0, 45.0), gammas_deg=(90.0, 30.0, 0.0))
    assert res["max_error_rft_vertical"] < 1e-6 and res["max_error_horizontal"] < 1e-6
    assert res["max_difference_paper_vs_rft_vertical"] > 0.3    # e.g. a plate moving sideways
    flat_side = next(r for r in res["rows"] if r["beta_deg"] == 0.0 and r["gamma_deg"] == 0.0)
    assert flat_side["paper_Fz_norm"] == pytest.approx(1.0)
    assert flat_side["rft_Fz_norm"] == pytest.approx(0.375, abs=1e-3)


def test_foot_rotation_and_hydrostatic_run_on_the_rft_model():
    from terrainrun.validation.foot_rotation import run_foot_rotation
    from terrainrun.validation.hydrostatic import run_hydrostatic
    paper = run_foot_rotation(n_steps=400)
    rft = run_foot_rotation(n_steps=400, granular_model="rft")
    assert rft["granular_model"] == "rft"
    # the rotating foot gets alpha_z(beta, pi/2) < cos(beta) at mid rotation: it sinks deeper ...
    assert rft["z_max_m"] > 1.1 * paper["z_max_m"]
    # ... and the paper's 1/(alpha A) scaling still holds (the law stays linear in A)
    assert rft["E_substrate_ratio_double_area"] == pytest.approx(0.5, rel=0.02)
    # a horizontal plate pushed down: the calibrated RFT bed gives the configured alpha, 35 x water
    assert run_hydrostatic(granular_model="rft")["sand_to_water_force_ratio"] == pytest.approx(3.5e5 / 1.0e4,
                                                                                                rel=0.02)
    with pytest.raises(ValueError, match="granular_model"):
        run_foot_rotation(granular_model="dem")


@pytest.mark.parametrize("sub", ["tendon", "all"])
def test_validate_out_that_is_a_file_is_refused_before_any_work(sub, tmp_path, capsys, monkeypatch):
    target = tmp_path / "a_file"
    target.write_text("x")
    ran = []
    monkeypatch.setitem(V.EXPERIMENTS, "tendon", (lambda **kw: ran.append(1), V.EXPERIMENTS["tendon"][1]))
    assert main(["validate", sub, "--out", str(target)]) == 2
    assert "--out" in capsys.readouterr().err and not ran
