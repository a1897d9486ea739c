"""Airframe loading (three forms), validation messages and effectiveness physics."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import AIRFRAMES, REPO

from mheli_sym.airframe import load_airframe, make_airframe, reference_airframe_path
from mheli_sym.errors import AirframeError

PHYS = dict(thrust_coefficient=8.5e-6, torque_coefficient=1.4e-7, motor_time_constant=0.0125, motor_gain=1150.0)
E_X = [[1, 1, 1, 1], [-1, 1, 1, -1], [1, -1, 1, -1], [1, 1, -1, -1]]


def test_bundled_reference_is_the_example_file():
    assert reference_airframe_path().read_bytes() == (AIRFRAMES / "paper_quad.toml").read_bytes()
    assert reference_airframe_path().is_relative_to(REPO / "mheli_sym")


def test_paper_form_and_geometry_form_agree_on_the_x_quad():
    paper = load_airframe(AIRFRAMES / "paper_quad.toml")
    geom = load_airframe(AIRFRAMES / "quad_x.toml")
    np.testing.assert_allclose(paper.effectiveness, geom.effectiveness, atol=1e-15)
    np.testing.assert_array_equal(paper.contribution, geom.contribution)
    np.testing.assert_allclose(paper.allocation, geom.allocation, atol=1e-12)
    np.testing.assert_allclose(paper.positions, geom.positions, atol=0)
    # d_i = l / sqrt(2) for the X quad with arm length l
    arm_length = np.linalg.norm(geom.positions[:, :2], axis=1)
    np.testing.assert_allclose(arm_length / np.sqrt(2), 0.174, rtol=1e-15)


def test_reference_quad_hover_and_thrust_to_weight():
    af = load_airframe(reference_airframe_path())
    w_hover = np.sqrt(af.mass * af.gravity / af.thrust_coefficients.sum())
    u_hover = w_hover / af.motor_gains[0]
    assert 0.5 <= u_hover <= 0.66
    assert af.thrust_to_weight == pytest.approx(1.0 / u_hover**2, rel=1e-12)
    assert 1.9 <= af.thrust_to_weight <= 2.4


def test_missing_file_is_an_airframe_error(tmp_path):
    with pytest.raises(AirframeError, match="nope.toml: file not found"):
        load_airframe(tmp_path / "nope.toml")


def test_unknown_top_level_key_has_did_you_mean(tmp_path):
    text = (AIRFRAMES / "quad_x.toml").read_text().replace("mass = 2.0", "mas = 2.0")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(AirframeError, match=r"bad.toml: key 'mas': unknown key 'mas' in the top level; did you mean 'mass'\?"):
        load_airframe(path)


def test_all_rotors_same_spin_names_yaw():
    e = [row[:] for row in E_X]
    e[3] = [1, 1, 1, 1]
    with pytest.raises(AirframeError, match=r"all rotors spin the same way \(CCW\) -> yaw cannot be controlled"):
        make_airframe(name="q", mass=1.0, inertia=[0.01, 0.01, 0.02], contribution={"E": e, "arm": 0.2},
                      rotor_default=PHYS)
