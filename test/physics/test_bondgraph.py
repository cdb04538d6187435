"""The bond-graph library: causality, generated equations, closed forms and power balance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rocker_bogie_sim.physics.bondgraph import BondGraph, CausalityError
from rocker_bogie_sim.physics.bondgraph.codegen import ModelSpec, generate

R_A, L_A, K_T, J, B, TAU = 2.0, 1e-3, 0.05, 1e-4, 1e-4, 0.1


def motor_graph() -> BondGraph:
    """Se(V) -> 1_i: I(L), R(Ra), GY(k) -> 1_w: I(J), R(b), Se(-tau_load)."""
    g = BondGraph()
    g.add("u", "Se", law="V")
    g.add("1i", "1")
    g.add("L", "I", inertia=L_A)
    g.add("Ra", "R", law=f"{R_A} * f")
    g.add("gy", "GY", modulus=str(K_T))
    g.add("1w", "1")
    g.add("J", "I", inertia=J)
    g.add("b", "R", law=f"{B} * f")
    g.add("load", "Se", law=f"-{TAU}")
    for a, b in (("u", "1i"), ("1i", "L"), ("1i", "Ra"), ("1i", "gy"), ("gy", "1w"), ("1w", "J"), ("1w", "b"),
                 ("load", "1w")):
        g.bond(a, b)
    g.integrate("theta", "1w")
    return g


def test_dc_motor_steady_state_matches_closed_form():
    m = generate(motor_graph(), ModelSpec(inputs=["V"]))
    v = 12.0
    sol = solve_ivp(lambda t, x: m.derivative(t, x, np.array([v])), (0, 4.0), np.zeros(len(m.states)),
                    method="LSODA", rtol=1e-10, atol=1e-12)
    x = sol.y[:, -1]
    omega = x[m.states.index("p_J")] / J
    current = x[m.states.index("p_L")] / L_A
    # V = R i + k omega and k i = b omega + tau.
    omega_cf = (K_T * v / R_A - TAU) / (B + K_T * K_T / R_A)
    assert math.isclose(omega, omega_cf, rel_tol=1e-7)
    assert math.isclose(current, (v - K_T * omega_cf) / R_A, rel_tol=1e-7)


def test_power_balance_of_the_motor():
    m = generate(motor_graph(), ModelSpec(inputs=["V"]))
    u = np.array([12.0])
    n_probe = {name: i for i, name in enumerate(m.probes)}
    aug = len(m.states)

    def f(t, y):
        dx = np.empty(aug)
        pr = np.empty(len(m.probes))
        m.rhs(t, y[:aug], u, dx, pr)
        return np.concatenate([dx, [pr[n_probe["P_source"]], pr[n_probe["P_dissipated"]]]])

    sol = solve_ivp(f, (0, 0.5), np.zeros(aug + 2), method="LSODA", rtol=1e-10, atol=1e-12)
    e_end = m.evaluate_probes(0.5, sol.y[:aug, -1], u)["E_stored"]
    supplied, dissipated = sol.y[aug, -1], sol.y[aug + 1, -1]
    assert supplied > 1.0
    assert math.isclose(supplied, e_end + dissipated, rel_tol=1e-6)


def test_every_line_names_its_element():
    m = generate(motor_graph(), ModelSpec(inputs=["V"]))
    body = [line for line in m.source.splitlines()[1:] if "=" in line and "probes is not None" not in line]
    assert all("#" in line for line in body if not line.strip().startswith(("p_", "V =")))
    assert "# gy" in m.source and "# Ra" in m.source and "dp_L/dt" in m.source


def test_two_inertias_on_a_rigid_gear_are_derivative_causality():
    g = BondGraph()
    g.add("u", "Se", law="1.0")
    g.add("1a", "1")
    g.add("Ia", "I", inertia=1.0)
    g.add("tf", "TF", modulus="10.0")
    g.add("1b", "1")
    g.add("Ib", "I", inertia=1.0)
    for a, b in (("u", "1a"), ("1a", "Ia"), ("1a", "tf"), ("tf", "1b"), ("1b", "Ib")):
        g.bond(a, b)
    with pytest.raises(CausalityError, match="derivative causality"):
        g.assign_causality()


def test_mass_spring_damper_energy_decays_by_its_dissipation():
    g = BondGraph()
    g.add("1v", "1")
    g.add("m", "I", inertia=2.0)
    g.add("k", "C", compliance=1.0 / 50.0)
    g.add("c", "R", law="0.3 * f")
    for el in ("m", "k", "c"):
        g.bond("1v", el)
    model = generate(g, ModelSpec())
    x0 = np.zeros(len(model.states))
    x0[model.states.index("p_m")] = 2.0  # 1 m/s
    sol = solve_ivp(lambda t, x: model.derivative(t, x, np.zeros(0)), (0, 5.0), x0, rtol=1e-10, atol=1e-12,
                    dense_output=True)
    # Natural frequency sqrt(k/m) = 5 rad/s: the displacement state oscillates at it.
    omega_d = math.sqrt(50.0 / 2.0 - (0.3 / 4.0) ** 2)
    q = sol.sol(np.linspace(0, 5, 2001))[model.states.index("q_k")]
    crossings = np.nonzero(np.diff(np.sign(q)) != 0)[0]
    period = 2 * np.mean(np.diff(crossings)) * (5.0 / 2000)
    assert math.isclose(period, 2 * math.pi / omega_d, rel_tol=1e-2)
    e = [model.evaluate_probes(0, sol.sol(t), np.zeros(0))["E_stored"] for t in (0.0, 5.0)]
    assert e[1] < e[0]


def test_bad_graphs_are_named():
    g = BondGraph()
    with pytest.raises(ValueError, match="unknown bond-graph element kind 'Q'"):
        g.add("x", "Q")
    g.add("a", "1")
    with pytest.raises(ValueError, match="unknown element 'nope'"):
        g.bond("a", "nope")
    g.add("i", "I", inertia=1.0)
    g.bond("a", "i")
    with pytest.raises(ValueError, match="junction 'a' needs at least two bonds"):
        g.validate()


def test_causality_error_is_a_project_error():
    from rocker_bogie_sim.errors import RockerBogieError
    from rocker_bogie_sim.physics.bondgraph import CausalityError

    assert issubclass(CausalityError, RockerBogieError)
