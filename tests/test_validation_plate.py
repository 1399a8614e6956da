"""``terrainrun validate plate`` with custom plates and alphas, and the RFT bed's calibration on
the plate test. Expected values are the configured inputs (alpha, plate size) or RFT's
published coefficients, never numbers the code under test produced."""
import json
import math

import numpy as np
import pytest

from terrainrun.cli.main import main
from terrainrun.physics import granular as G
from terrainrun.validation import plate as P
from terrainrun.validation import report
from terrainrun.validation.plate import run_plate

# floats through SIMD, BLAS and libm: .ci/run runs these again with numpy's CPU dispatch reduced
pytestmark = pytest.mark.numerics

FAST = dict(dt_s=5e-3)          # 0.05 mm per step: 1520 steps per push, as resolved as the fit needs
ALPHAS_N_PER_M3 = (1.0e5, 2.2e5, 3.5e5, 6.0e5)
# (length, width) in m: the paper's A1, a custom plate, and a small one whose side walls
# (0.6 cm high) have 2.4 times its bottom area
PLATES_M = ((0.076, 0.025), (0.05, 0.033), (0.01, 0.01))


def test_custom_plate_is_compared_with_the_configured_alpha(capsys):
    """The issue's command: one plate that is not the paper's, alpha not the paper's."""
    assert main(["validate", "plate", "--length-cm", "5.0", "--width-cm", "3.3", "--alpha", "2.2e5",
                 "--dt", "5e-3", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["alpha_configured_N_per_m3"] == 2.2e5
    (plate,) = doc["plates"]
    assert plate["area_m2"] == pytest.approx(0.05 * 0.033)
    assert plate["fitted_alpha_N_per_m3"] == pytest.approx(2.2e5, rel=0.02)
    alpha_rows = [r for r in doc["checks"] if "fitted alpha" in r["check"]]
    assert len(alpha_rows) == 1 and len(doc["checks"]) == 3
    assert alpha_rows[0]["paper"] == 2.2e5           # the configured alpha, not the paper's 3.5e5
    # shown: the paper's own alpha in the paper column, the band around the configured one apart
    assert alpha_rows[0]["paper_value"] == 3.5e5 and alpha_rows[0]["paper_shown"] == "3.5e+05 (Eqn 1, Fig. 10)"
    assert alpha_rows[0]["accepted"] == "[2.156e+05, 2.244e+05] (configured alpha ± 2%)"
    assert alpha_rows[0]["simulated"] == pytest.approx(2.2e5, rel=0.02)
    assert all(r["pass"] for r in doc["checks"])
    assert "A1" not in plate["plate"] and "5 x 3.3 cm" in alpha_rows[0]["check"]


def test_three_custom_plates_each_get_their_rows():
    r = run_plate(lengths_m=(0.02, 0.09, 0.02), width_m=0.015, alpha_N_per_m3=6e5, **FAST)
    rows = report.build_rows({"plate": r})
    assert len(rows) == 3 * 3
    names = [p["plate"] for p in r["plates"]]
    assert len(set(names)) == 3
    for p in r["plates"]:
        assert p["fitted_alpha_N_per_m3"] == pytest.approx(6e5, rel=0.02)
        assert p["max_penetration_force_N"] == pytest.approx(6e5 * 0.076 * p["length_m"] * 0.015, rel=0.02)
    assert all(row["pass"] for row in rows)


def test_alpha_row_fails_when_the_fit_misses_the_configured_alpha():
    """A fit of the paper's 3.5e5 in a run configured with 2.2e5 is a disagreement."""
    r = run_plate(lengths_m=(0.05,), width_m=0.033, alpha_N_per_m3=2.2e5, **FAST)
    r["plates"][0]["fitted_alpha_N_per_m3"] = 3.5e5
    (alpha_row,) = [row for row in report.build_rows({"plate": r}) if "fitted alpha" in row["check"]]
    assert alpha_row["paper"] == 2.2e5 and not alpha_row["pass"]


@pytest.mark.parametrize("alpha", ALPHAS_N_PER_M3)
@pytest.mark.parametrize("length_m, width_m", PLATES_M)
def test_rft_plate_test_returns_the_configured_alpha(alpha, length_m, width_m):
    """The RFT bed calibrated on the plate test: within 2% of the configured alpha for any
    alpha and plate (before the calibration: +7.6% on A1 and +29% on the 1 x 1 cm plate, at
    every alpha, from the side walls)."""
    r = run_plate(lengths_m=(length_m,), width_m=width_m, alpha_N_per_m3=alpha, granular_model="rft", **FAST)
    assert r["fitted_alpha_N_per_m3"] == pytest.approx(alpha, rel=0.02)
    assert r["r_squared"] > 0.99
    assert r["max_penetration_force_N"] == pytest.approx(alpha * 0.076 * length_m * width_m, rel=0.02)
    assert all(row["pass"] for row in report.build_rows({"plate": r}))


def test_rft_scale_is_calibrated_for_other_coefficients(monkeypatch):
    """zeta = alpha / alpha_z(0, pi/2) is a calibration, not the identity of the generic set: a
    medium whose coefficients give alpha_z(0, pi/2) = 1.1 still returns the configured alpha."""
    monkeypatch.setitem(G.RFT_COEFFS, "A00", G.RFT_COEFFS["A00"] + 0.1)
    coeffs = G.rft_coefficients()
    assert G.rft_alpha_z(0.0, np.pi / 2, coeffs) == pytest.approx(1.1)
    assert G.rft_zeta_N_per_m3(2.2e5, coeffs) == pytest.approx(2.2e5 / 1.1)
    r = run_plate(lengths_m=(0.038,), alpha_N_per_m3=2.2e5, granular_model="rft", **FAST)
    assert r["fitted_alpha_N_per_m3"] == pytest.approx(2.2e5, rel=0.02)


def test_a_side_wall_as_an_element_would_add_rfts_edgewise_stress():
    """Why the plate's walls are not elements: a vertical wall pushed straight down gets RFT's
    thin-plate edgewise coefficient alpha_z(pi/2, pi/2) = 0.206 - 0.169 + 0.358 - 0.212 - 0.055
    = 0.128 (and nothing from Eqn 1, projected area 0)."""
    depth, area = 0.02, 1e-4
    args = (np.array([[0.0, 0.0, -depth]]), np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 0.0, -0.01]]),
            np.array([area]), 3.5e5, np.zeros(1), np.full((1, 2), np.nan))
    f_rft = G.granular_forces(*args, model="rft")[0]
    f_paper = G.granular_forces(*args, model="paper")[0]
    assert f_rft[0, 2] == pytest.approx(0.128 * 3.5e5 * depth * area, rel=1e-9)
    assert f_paper[0, 2] == 0.0
    _, nrm, _ = P.plate_elements(0.076, 0.025)
    assert np.all(np.abs(nrm[:, 2]) == 1.0)          # the plate test: bottom-face elements only


def test_plate_elements_cover_the_bottom_face():
    pos, nrm, area = P.plate_elements(0.05, 0.033, n_length=5, n_width=3)
    assert area.sum() == pytest.approx(0.05 * 0.033)
    assert np.all(np.abs(pos[:, 0]) < 0.025) and np.all(np.abs(pos[:, 1]) < 0.0165)
    assert np.all(pos[:, 2] == 0.0)


@pytest.mark.parametrize("argv, option, shown", [
    (["--alpha", "0"], "--alpha", "0.0"),
    (["--alpha=-2.2e5"], "--alpha", "-220000.0"),
    (["--alpha", "nan"], "--alpha", "nan"),
    (["--alpha", "inf"], "--alpha", "inf"),
    (["--length-cm", "inf"], "--length-cm", "inf"),
    (["--length-cm", "5.0", "nan"], "--length-cm", "nan"),
    (["--width-cm", "-3.3"], "--width-cm", "-3.3"),
    (["--thickness-cm", "0"], "--thickness-cm", "0.0"),
    (["--depth-cm", "-7.6"], "--depth-cm", "-7.6"),
])
def test_bad_plate_inputs_are_named_before_any_work(argv, option, shown, capsys, monkeypatch):
    def no_work(*a, **k):
        raise AssertionError("the plate was pushed before the inputs were checked")
    monkeypatch.setattr(P, "push_pull", no_work)
    assert main(["validate", "plate", *argv]) == 2
    err = capsys.readouterr().err
    assert f"{option} has value {shown}; allowed:" in err
    assert ("finite" in err) if ("nan" in shown or "inf" in shown) else ("positive" in err)


@pytest.mark.parametrize("kwargs, name", [
    (dict(alpha_N_per_m3=math.nan), "alpha_N_per_m3"),
    (dict(alpha_N_per_m3=-1.0), "alpha_N_per_m3"),
    (dict(lengths_m=()), "lengths_m"),
    (dict(lengths_m=(0.05, 0.0)), "lengths_m"),
    (dict(width_m=math.inf), "width_m"),
    (dict(depth_m=0.012), "depth_m"),            # no submerged range between 2 thicknesses
    (dict(granular_model="dem"), "granular_model"),
])
def test_run_plate_rejects_bad_inputs_before_any_work(kwargs, name, monkeypatch):
    def no_work(*a, **k):
        raise AssertionError("the plate was pushed before the inputs were checked")
    monkeypatch.setattr(P, "push_pull", no_work)
    with pytest.raises(ValueError, match=rf"^{name} has (value|no value)") as err:
        run_plate(**kwargs)
    assert "allowed" in str(err.value)


@pytest.mark.integration
def test_validate_all_checks_the_rft_bed_and_a_custom_plate():
    """``validate all`` runs the issue's two cases: the paper's plates on the RFT bed (3.77e5,
    +7.6%, before the calibration) and a 5.0 x 3.3 cm plate configured with alpha = 2.2e5."""
    import terrainrun.validation as V
    expected = {"plate_rft": [3.5e5, 3.5e5], "plate_custom": [2.2e5]}
    for name, alphas in expected.items():
        rows = report.build_rows({name: V.EXPERIMENTS[name][0]()})
        alpha_rows = [r for r in rows if "fitted alpha" in r["check"]]
        assert [r["paper"] for r in alpha_rows] == alphas
        assert [r["simulated"] for r in alpha_rows] == pytest.approx(alphas, rel=0.02)
        assert len(rows) == 3 * len(alphas) and all(r["pass"] for r in rows), name
        assert all(r["experiment"] == name for r in rows)
        assert all(("rft bed" in r["check"]) == (name == "plate_rft") for r in rows)
