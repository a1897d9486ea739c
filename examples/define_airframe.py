"""Define a multirotor in Python, trim it in hover, build the paper's attitude model and inspect it.

Run: ``python examples/define_airframe.py``

Steps (reference paper, section 2 and 3.2):
1. ``make_airframe``: a hexarotor in X layout from rotor positions and spin directions (geometry form);
   E and D_s (eqs. 4, 5, 9) are derived from the geometry.
2. ``UniversalModel``: the CasADi model f(x, U, d) of eqs. (1)-(9).
3. ``trim_hover``: U = D_s u with f = 0.
4. ``linearize(..., model="attitude")``: x = (phi theta psi p q r w1..w6), y = (phi theta psi p q r),
   virtual inputs (uT uphi utheta upsi); poles and controllability (PBH rank test).
5. ``channel``: the roll-channel nominal model uphi -> phi at a constant roll rate (the DOB's G_n).
"""

from __future__ import annotations

import numpy as np

from mheli_sym import UniversalModel, make_airframe


def hexarotor():
    """A 2.4 kg hexarotor X (arm 0.275 m); coefficients of a 10-inch propeller class rotor."""
    arm = 0.275  # [m]
    rotors = []
    for i in range(6):
        azimuth = np.deg2rad(30.0 + 60.0 * i)  # X layout: no rotor on the nose
        rotors.append({
            "name": f"m{i + 1}",
            "position": [arm * np.cos(azimuth), arm * np.sin(azimuth), 0.0],  # FRD [m]
            "direction": "CCW" if i % 2 == 0 else "CW",
        })
    return make_airframe(
        name="py_hex",
        mass=2.4,                                # [kg]
        inertia=[0.045, 0.045, 0.08],            # [kg m^2]
        drag=[0.08, 0.08, 0.12],                 # [N/(m/s)^2]
        rotors=rotors,
        rotor_default={
            "thrust_coefficient": 8.5e-6,        # K_T [N/(rad/s)^2]
            "torque_coefficient": 1.36e-7,       # C_Q [N m/(rad/s)^2]
            "motor_time_constant": 0.02,         # tau_m [s]
            "motor_gain": 1000.0,                # [rad/s per unit command]
        },
    )


def pbh_uncontrollable(a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> dict[complex, int]:
    """PBH test: {eigenvalue lam: n - rank [A - lam I, B]} for the deficient ones; empty = controllable."""
    n = a.shape[0]
    bad = {}
    for lam in np.unique(np.round(np.linalg.eigvals(a), 9)):
        s = np.linalg.svd(np.hstack([a - lam * np.eye(n), b]), compute_uv=False)
        deficiency = int(np.sum(s <= tol * s[0])) + max(0, n - s.size)
        if deficiency:
            bad[complex(lam)] = deficiency
    return bad


def main() -> None:
    af = hexarotor()
    print(f"airframe {af.name}: {af.n_rotors} rotors, mass {af.mass} kg, thrust/weight {af.thrust_to_weight:.2f}")
    with np.printoptions(precision=3, suppress=True):
        print("E (thrust, roll, pitch, yaw) =\n", af.contribution)
        print("D_s =\n", af.allocation)

    model = UniversalModel(af)
    hover = model.trim_hover()
    print(f"\nhover: U = {np.round(hover.U, 4)}, u = {np.round(hover.u, 4)}, residual {hover.residual:.1e}")

    att = model.linearize(hover, model="attitude")
    print(f"\nattitude model at hover: states {att.state_names}")
    print(f"  inputs {att.input_names}, outputs {att.output_names}")
    poles = np.linalg.eigvals(att.A)
    print("  poles:", np.round(np.sort_complex(poles), 4))
    for name, lin in (("virtual inputs", att), ("motor inputs", model.linearize(hover, model="attitude",
                                                                              inputs="motors"))):
        bad = pbh_uncontrollable(lin.A, lin.B)
        text = "controllable" if not bad else "uncontrollable modes " + ", ".join(
            f"{lam.real:g} (x{k})" for lam, k in bad.items())
        print(f"  PBH test with {name}: {text}")
    print("  (4 virtual inputs cannot steer 6 rotor speeds independently: N - 4 = 2 stable motor modes stay"
          " uncontrollable, the model is stabilisable)")

    rate = model.trim_rate(p=2.0)
    g_roll = model.channel(rate, input="uphi", output="phi", minimal=True)
    print(f"\nroll channel uphi -> phi at p = 2 rad/s: {g_roll.nstates} states after minimal realisation")
    print("  poles:", np.round(np.sort_complex(np.linalg.eigvals(g_roll.A)), 4))
    g1 = (g_roll.C @ np.linalg.solve(1j * np.eye(g_roll.nstates) - g_roll.A, g_roll.B))[0, 0]
    print(f"  G(j 1 rad/s): magnitude {abs(g1):.4g}, phase {np.degrees(np.angle(g1)):.1f} deg")


if __name__ == "__main__":
    main()
