"""The rover's bond graph (thesis ch. 5, completed) and its generated state equations.

Junction structure (names as in the graph; every other flow follows from these):

* ``1_Gx``, ``1_Gy``: body CoM velocity; I = body mass; Se = weight and external F_x, F_y.
* ``1_rho``: body (= rocker, phi = rho) angular velocity; I = body pitch inertia about G;
  Se = external moment M.
* ``1_psi``: bogie absolute angular velocity; I = bogie inertia about K (a small physical
  link inertia from config: it keeps every storage element in integral causality).
* ``0_beta`` -> ``1_beta``: the bogie's relative angle beta = psi - rho; the bogie end stops
  (unilateral C and Hunt-Crossley R) sit on 1_beta.
* ``1_Px``, ``1_Py`` for P in C, K (on the rocker/body): v_P = v_G + rho' x (P - G), built
  with a 0-junction and an MTF whose modulus is the lever arm; A and B likewise from K with psi'.
* Per wheel i: ``0_ti``/``1_ti`` (tangential velocity of the centre, MTFs cos a, sin a) and
  ``0_ni``/``1_ni`` (normal velocity, MTFs -sin a, cos a); the ground C (unilateral spring on
  the geometric penetration) and R (Hunt-Crossley damper) on 1_ni; the rim 0_slipi: r omega =
  v_t + v_slip, with the traction R (regularised Coulomb, mu N tanh(v_slip / v_eps)) on
  1_slipi.
* Per wheel i, the motor, whose stator is bolted to the link that carries the wheel (the bogie
  for A and B, the rocker/body for C): Se (armature voltage) -> ``1_ii`` (current; I =
  inductance, R = resistance) -> GY (k_t) -> ``1_mi`` (motor shaft) -> TF (1/n) -> ``1_ri``
  (the wheel's speed relative to its link; I = wheel inertia plus the rotor and gearhead inertia
  reflected through the gear, n^2 J_rotor; R = motor Coulomb friction and gear losses) ->
  ``0_wi``, which splits the relative speed into the wheel's absolute speed ``1_wi`` (the rim:
  traction, rolling resistance) and the link's rate (wheel speeds count clockwise, link rates
  counter-clockwise: omega_rel = omega_w + omega_link). The common effort of 0_wi, the torque
  the drive puts on the wheel, reacts on the link: with the axle force, that is the traction
  acting on the link at the contact point (the lever arms of eqs. 4.11/4.12). The rolling
  resistance c N r reacts there too (the normal force acts c r ahead of the contact point).
* Inertia of the relative motion: clockwise, the rotor turns at n omega_rel - omega_link and the
  wheel at omega_rel - omega_link, so the kinetic energy has a cross term -(J_wheel + n J_rotor)
  omega_rel omega_link and a link term (J_wheel + J_rotor) omega_link^2 / 2. Both are left out:
  with the default config, J_wheel + n J_rotor = 2.3e-3 kg m^2 against 0.0716 kg m^2 on the
  relative motion (3.2 %), and J_wheel + J_rotor = 2.0e-3 kg m^2 per wheel against the 0.02 kg m^2 bogie and
  the 0.616 kg m^2 body. Keeping them would put one of the three inertias at 0_wi in derivative
  causality (a mass matrix that is not diagonal); the graph keeps every storage integral.

The displacement states x_G, y_G, rho, psi integrate the flows of 1_Gx, 1_Gy, 1_rho, 1_psi.
The signals (positions, contact normals, penetrations, lever arms) are computed from them and
from the terrain, and modulate the MTFs and the ground and stop elements.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources

import numpy as np

from .bondgraph.codegen import Assign, CompiledModel, ModelSpec, generate
from .bondgraph.core import BondGraph
from .bondgraph.native import EngineChoice, NativeModel, build_native, c_source
from .motor import reflected_inertia_kg_m2
from .params import WHEELS, RoverParams
from .terrain import Terrain, closest_on_segment, flat

SLOTS = ("1", "2")
"""Contact slots per wheel: a wheel in a corner touches two features (floor and wall) at once."""
_SECOND_CONTACT_DEG = 20.0
"""A second contact of a wheel must push in a direction this different from the first's."""
BODY_POINTS = ("C", "K")
"""Points of the rocker/body with velocity junctions (D only moves with them: a signal)."""
BOGIE_POINTS = ("A", "B")
INPUTS = ("u_A", "u_B", "u_C", "F_x", "F_y", "M_z")
"""Model inputs: armature voltages (V) of the front, middle, rear motor; external force (N)
and moment (N m) at the body CoM."""


def terrain_contact_function(terrain: Terrain) -> Callable[[float, float], tuple[float, ...]]:
    """A fast pure-Python contact query for the generated code, with two contact slots.

    Returns (d1, nx1, ny1, d2, nx2, ny2): the signed distance from the point to the closest
    point of the profile and the unit normal there (from the profile towards the point;
    negative distance inside the solid), then the same for the closest point whose normal
    differs by more than 20 degrees (a wheel in a corner touches the floor and the wall at
    once; a face and the edge at its top are one contact). With no such point the second slot
    is far away (d2 = 1e3 m).
    """
    segs = [tuple(row) for row in terrain_segments(terrain).reshape(-1, 7).tolist()]
    sqrt = math.sqrt

    flat_segs = [seg for seg in segs if seg[2] > 0.0]
    cos_sep = math.cos(math.radians(_SECOND_CONTACT_DEG))
    reach2 = 1.0  # (m^2): features farther than 1 m never touch a wheel

    def below(px: float, py: float) -> bool:
        for ax, ay, dx, dy, _, _, _ in flat_segs:
            if ax <= px < ax + dx:
                return py < ay + (px - ax) / dx * dy
        return False

    def one(px: float, py: float, seg: tuple[float, ...], qx: float, qy: float, d2: float,
            at_end: bool) -> tuple[float, ...]:
        dist = sqrt(d2)
        if dist > 1e-12:
            nx, ny = (px - qx) / dist, (py - qy) / dist
            # Inside the solid: behind the segment, or (at a vertex) below the profile.
            inside = below(px, py) if at_end else nx * seg[5] + ny * seg[6] < 0.0
            if inside:
                return -dist, -nx, -ny
            return dist, nx, ny
        return 0.0, seg[5], seg[6]

    def contact(px: float, py: float) -> tuple[float, ...]:
        # First pass: the closest point. Second pass: the closest point whose direction to the
        # wheel centre differs from the first's by more than _SECOND_CONTACT_DEG (the face and
        # the edge at its top are one contact; the floor and the face are two).
        best = 1e300
        b: tuple[float, float, tuple[float, ...], bool] = (0.0, 0.0, segs[0], False)
        cand = []
        for seg in segs:
            qx, qy, d2, where = closest_on_segment(px, py, seg)
            end = where != 0
            cand.append((d2, qx, qy, seg, end))
            if d2 < best:
                best, b = d2, (qx, qy, seg, end)
        first = one(px, py, b[2], b[0], b[1], best, b[3])
        second = 1e300
        c = b
        for d2, qx, qy, seg, end in cand:
            if d2 >= second or d2 > reach2:
                continue
            dist = sqrt(d2)
            if dist <= 1e-12:
                continue
            if ((px - qx) * first[1] + (py - qy) * first[2]) / dist * (1.0 if first[0] >= 0.0 else -1.0) > cos_sep:
                continue
            second, c = d2, (qx, qy, seg, end)
        if second >= 1e299:
            return (*first, 1e3, 0.0, 1.0)
        return (*first, *one(px, py, c[2], c[0], c[1], second, c[3]))

    return contact


def terrain_contact_c() -> str:
    """The C of the contact query, ``terrain_contact`` (physics/terrain_contact.c, the same
    algorithm as :func:`terrain_contact_function`), with its angle between two contacts defined."""
    text = resources.files("rocker_bogie_sim.physics").joinpath("terrain_contact.c").read_text(encoding="utf-8")
    return f"#define SECOND_CONTACT_COS {math.cos(math.radians(_SECOND_CONTACT_DEG))!r}\n{text}"


def settle_c() -> str:
    """The C of the settling's first search (physics/settle.c, ``rbs_settle_rear``: :func:`.settle.settle`
    with the model's library), a helper of the planar model's library."""
    return resources.files("rocker_bogie_sim.physics").joinpath("settle.c").read_text(encoding="utf-8")


def terrain_segments(terrain: Terrain) -> np.ndarray:
    """Flat array of segments (ax, ay, dx, dy, 1/len^2, n_x, n_y) for the C contact query."""
    rows = []
    for (ax, ay), (bx, by) in zip(terrain._p0.tolist(), terrain._p1.tolist(), strict=True):
        dx, dy = bx - ax, by - ay
        length = math.hypot(dx, dy)
        rows.append((ax, ay, dx, dy, 1.0 / (length * length), -dy / length, dx / length))
    return np.array(rows, dtype=float).ravel()


@dataclass
class RoverModel(EngineChoice):
    """The compiled rover model and the indices a simulator needs.

    ``rhs`` is the C engine when a C compiler is available (``engine == "c"``), else the
    generated Python; both come from the same equations.
    """

    params: RoverParams
    terrain: Terrain
    compiled: CompiledModel
    native: NativeModel | None = None


def build_graph(params: RoverParams) -> BondGraph:
    """The rover's bond graph (elements documented with their units)."""
    p = params
    g = BondGraph()
    m = p.motor
    # ---- body and bogie
    g.add("1_Gx", "1", doc="body CoM velocity along X (m/s)", group="body")
    g.add("1_Gy", "1", doc="body CoM velocity along Y (m/s)", group="body")
    g.add("1_rho", "1", doc="rocker = body angular velocity (rad/s)", group="body")
    g.add("1_psi", "1", doc="bogie absolute angular velocity (rad/s)", group="bogie")
    g.add("I_mx", "I", inertia="mass_kg", doc=f"body mass {p.mass_kg} kg", group="body")
    g.add("I_my", "I", inertia="mass_kg", doc=f"body mass {p.mass_kg} kg", group="body")
    g.add("I_J", "I", inertia="pitch_inertia_kg_m2", doc="body pitch inertia about G (kg m^2)", group="body")
    g.add("I_bogie", "I", inertia="bogie_inertia_kg_m2", doc="bogie inertia about K (kg m^2)", group="bogie")
    g.add("Se_weight", "Se", law="-weight_n", doc="weight m g (N)", group="body")
    g.add("Se_Fx", "Se", law="F_x", doc="external force F_x at G (N)", group="body")
    g.add("Se_Fy", "Se", law="F_y", doc="external force F_y at G (N)", group="body")
    g.add("Se_M", "Se", law="M_z", doc="external moment M at G (N m)", group="body")
    for j, i in (("1_Gx", "I_mx"), ("1_Gy", "I_my"), ("1_rho", "I_J"), ("1_psi", "I_bogie")):
        g.bond(j, i)
    g.bond("Se_weight", "1_Gy")
    g.bond("Se_Fx", "1_Gx")
    g.bond("Se_Fy", "1_Gy")
    g.bond("Se_M", "1_rho")
    g.integrate("x_G", "1_Gx")
    g.integrate("y_G", "1_Gy")
    g.integrate("rho", "1_rho")
    g.integrate("psi", "1_psi")
    # ---- bogie relative angle and end stops
    g.add("0_beta", "0", doc="bogie joint torque (common effort)", group="bogie")
    g.add("1_beta", "1", doc="bogie relative angular velocity beta' = psi' - rho' (rad/s)", group="bogie")
    g.add("C_stop", "C", law="stop_k_nm_per_rad * over_beta",
          energy="0.5 * stop_k_nm_per_rad * over_beta * over_beta",
          doc="bogie end stops: unilateral spring on the overshoot of beta (N m/rad)", group="bogie")
    g.add("R_stop", "R", law="stop_c_nm_s_per_rad2 * fabs(over_beta) * f",
          doc="bogie end stops: Hunt-Crossley damper (N m s/rad^2)", group="bogie")
    g.bond("1_psi", "0_beta")
    g.bond("0_beta", "1_rho")
    g.bond("0_beta", "1_beta")
    g.bond("1_beta", "C_stop")
    g.bond("1_beta", "R_stop")
    # ---- points of the rocker/body (from G) and of the bogie (from K)
    for name in (*BODY_POINTS, *BOGIE_POINTS):
        base, spin = ("G", "rho") if name in BODY_POINTS else ("K", "psi")
        grp = "body" if name in BODY_POINTS else "bogie"
        for axis in ("x", "y"):
            g.add(f"0_{name}{axis}", "0", doc=f"force at {name} along {axis.upper()} (common effort)", group=grp)
            g.add(f"1_{name}{axis}", "1", doc=f"velocity of {name} along {axis.upper()} (m/s)", group=grp)
            g.add(f"MTF_{name}{axis}", "MTF", modulus=f"lever_{name}{axis}",
                  doc=f"{spin}' x ({name} - {base}), {axis} part (m)", group=grp)
            g.bond(f"1_{base}{axis}", f"0_{name}{axis}")
            g.bond(f"1_{spin}", f"MTF_{name}{axis}")
            g.bond(f"MTF_{name}{axis}", f"0_{name}{axis}")
            g.bond(f"0_{name}{axis}", f"1_{name}{axis}")
    # ---- wheels: contact frame, ground, traction, motor
    r = p.wheel_radius_m
    gr = p.ground
    n = m.gear_ratio
    for w in WHEELS:
        for k in SLOTS:
            c = f"{w}{k}"  # contact slot k of wheel w
            grp = f"ground_{w}"
            g.add(f"0_t{c}", "0", doc=f"tangential force at {w}, contact {k} (common effort)", group=grp)
            g.add(f"1_t{c}", "1", doc=f"tangential velocity of wheel centre {w}, contact {k} (m/s)", group=grp)
            g.add(f"0_n{c}", "0", doc=f"normal force at {w}, contact {k} (common effort)", group=grp)
            g.add(f"1_n{c}", "1", doc=f"normal velocity of wheel centre {w}, contact {k} (m/s)", group=grp)
            for frame, axis, mod in (("t", "x", f"ca_{c}"), ("t", "y", f"sa_{c}"), ("n", "x", f"-sa_{c}"),
                                     ("n", "y", f"ca_{c}")):
                g.add(f"MTF_{frame}{c}{axis}", "MTF", modulus=mod, doc=f"contact frame at {w} ({k}): {mod}",
                      group=grp)
                g.bond(f"1_{w}{axis}", f"MTF_{frame}{c}{axis}")
                g.bond(f"MTF_{frame}{c}{axis}", f"0_{frame}{c}")
            g.bond(f"0_t{c}", f"1_t{c}")
            g.bond(f"0_n{c}", f"1_n{c}")
            g.add(f"C_ground{c}", "C", law=f"-ground_k_n_per_m * pen_{c}",
                  energy=f"0.5 * ground_k_n_per_m * pen_{c} * pen_{c}",
                  doc=f"ground stiffness {gr.stiffness_n_per_m:g} N/m on the penetration (unilateral)", group=grp)
            g.add(f"R_ground{c}", "R",
                  law=f"fmin(ground_c_n_s_per_m2 * pen_{c} * f, ground_k_n_per_m * pen_{c})",
                  doc=f"ground Hunt-Crossley damping {gr.damping_n_s_per_m2:g} N s/m^2 (never pulls)", group=grp)
            g.bond(f"1_n{c}", f"C_ground{c}", name=f"gC{c}")
            g.bond(f"1_n{c}", f"R_ground{c}", name=f"gR{c}")
            g.add(f"0_slip{c}", "0", doc=f"traction force at {w}, contact {k} (common effort)", group=grp)
            g.add(f"1_slip{c}", "1", doc=f"slip velocity r omega - v_t at {w}, contact {k} (m/s)", group=grp)
            g.add(f"R_traction{c}", "R",
                  law=f"mu * N_{c} * tanh(f / slip_velocity_m_s)",
                  doc=f"traction: regularised Coulomb, mu = {gr.friction_coefficient:g}", group=grp)
            g.add(f"TF_r{c}", "TF", modulus="wheel_radius_m", doc=f"wheel radius {r} m", group=grp)
            g.bond(f"TF_r{c}", f"0_slip{c}")
            g.bond(f"0_slip{c}", f"1_t{c}")
            g.bond(f"0_slip{c}", f"1_slip{c}")
            g.bond(f"1_slip{c}", f"R_traction{c}", name=f"tr{c}")
        mgrp = f"motor_{w}"
        link = "1_psi" if w in ("A", "B") else "1_rho"  # the motor's stator is bolted to this link
        j_eq = reflected_inertia_kg_m2(p)
        g.add(f"1_w{w}", "1", doc=f"wheel {w} absolute angular velocity (rad/s)", group=mgrp)
        g.add(f"0_w{w}", "0", doc=f"torque between wheel {w} and its link (common effort, N m)", group=mgrp)
        g.add(f"1_r{w}", "1", doc=f"wheel {w} angular velocity relative to its link (rad/s): the gear output",
              group=mgrp)
        g.add(f"I_w{w}", "I", inertia="wheel_inertia_eq_kg_m2",
              doc=f"wheel + reflected rotor inertia {j_eq:.4g} kg m^2, on the relative motion", group=mgrp)
        g.add(f"R_roll{w}", "R", law=f"rolling_m * (N_{w}1 + N_{w}2) * tanh(f / wheel_speed_rad_s)",
              doc=f"rolling resistance {gr.rolling_resistance:g} N r", group=mgrp)
        loss = f"gear_loss_nm_per_a * fabs(p_I_L{w} / inductance_h)"
        g.add(f"R_gear{w}", "R", law=f"(gear_friction_nm + {loss}) * tanh(f / wheel_speed_rad_s)",
              doc=f"motor Coulomb friction and gear losses (efficiency {m.gear_efficiency:g})", group=mgrp)
        # Wheel speeds count clockwise (forward rolling) and link rates counter-clockwise, so
        # omega_rel = omega_w + omega_link: the motor drives the relative motion, and the common
        # effort of 0_w (the torque the drive puts on the wheel) reacts on the link.
        g.bond(f"1_r{w}", f"0_w{w}")
        g.bond(f"0_w{w}", link)
        g.bond(f"0_w{w}", f"1_w{w}")
        g.bond(f"1_r{w}", f"I_w{w}")
        g.integrate(f"theta_{w}", f"1_r{w}")  # wheel angle relative to its link (rad): the encoder's
        g.bond(f"1_w{w}", f"R_roll{w}")
        g.bond(f"1_r{w}", f"R_gear{w}")
        for k in SLOTS:
            g.bond(f"1_w{w}", f"TF_r{w}{k}")
        g.add(f"Se_u{w}", "Se", law=f"u_{w}", doc=f"armature voltage of motor {w} (V)", group=mgrp)
        g.add(f"1_i{w}", "1", doc=f"armature current of motor {w} (A)", group=mgrp)
        g.add(f"I_L{w}", "I", inertia="inductance_h", doc=f"armature inductance {m.inductance_h:g} H", group=mgrp)
        g.add(f"R_a{w}", "R", law="resistance_ohm * f", doc=f"armature resistance {m.resistance_ohm} ohm",
              group=mgrp)
        g.add(f"GY_k{w}", "GY", modulus="torque_constant_nm_per_a",
              doc=f"torque constant {m.torque_constant_nm_per_a} N m/A", group=mgrp)
        g.add(f"1_m{w}", "1", doc=f"motor {w} shaft speed (rad/s)", group=mgrp)
        g.add(f"TF_n{w}", "TF", modulus="inverse_gear_ratio", doc=f"gear ratio {n:g}:1", group=mgrp)
        g.bond(f"Se_u{w}", f"1_i{w}")
        g.bond(f"1_i{w}", f"I_L{w}")
        g.bond(f"1_i{w}", f"R_a{w}")
        g.bond(f"1_i{w}", f"GY_k{w}")
        g.bond(f"GY_k{w}", f"1_m{w}")
        g.bond(f"1_m{w}", f"TF_n{w}")
        g.bond(f"TF_n{w}", f"1_r{w}")
    return g


POINT_VECTORS = (("G", "C"), ("G", "K"), ("G", "D"), ("K", "A"), ("K", "B"))
"""Link vectors (base, point) of the nominal geometry the equations turn with rho or psi."""


def model_parameters(params: RoverParams) -> dict[str, float]:
    """The numeric parameters of the rover's equations, by name, in the order of the parameter array
    ``P`` of the generated code. Their values are not in the generated source: one compiled model
    serves every parameter value (friction, voltage, geometry, motor, ground)."""
    p = params
    m, gr, ls, r = p.motor, p.ground, p.links, p.wheel_radius_m
    n = m.gear_ratio
    out = {
        "mass_kg": p.mass_kg, "pitch_inertia_kg_m2": p.pitch_inertia_kg_m2,
        "bogie_inertia_kg_m2": ls.bogie_inertia_kg_m2, "weight_n": p.mass_kg * p.gravity_m_s2,
        "stop_k_nm_per_rad": ls.bogie_stop_stiffness_nm_per_rad,
        "stop_c_nm_s_per_rad2": ls.bogie_stop_damping_nm_s_per_rad2,
        "ground_k_n_per_m": gr.stiffness_n_per_m, "ground_c_n_s_per_m2": gr.damping_n_s_per_m2,
        "mu": gr.friction_coefficient, "slip_velocity_m_s": gr.slip_velocity_m_s, "wheel_radius_m": r,
        "wheel_inertia_eq_kg_m2": reflected_inertia_kg_m2(p), "rolling_m": gr.rolling_resistance * r,
        "wheel_speed_rad_s": gr.wheel_speed_rad_s,
        "gear_loss_nm_per_a": (1.0 - m.gear_efficiency) * n * m.torque_constant_nm_per_a,
        "inductance_h": m.inductance_h, "gear_friction_nm": n * m.coulomb_friction_nm,
        "resistance_ohm": m.resistance_ohm, "torque_constant_nm_per_a": m.torque_constant_nm_per_a,
        "inverse_gear_ratio": 1.0 / n,
        "beta_lo_rad": p.limits.bogie_rad[0], "beta_hi_rad": p.limits.bogie_rad[1],
        # stiff rates (1/s) of the real-time stepper
        "rate_l_per_s": m.resistance_ohm / m.inductance_h,
        "k_tr_wheel": r ** 2 * gr.friction_coefficient / gr.slip_velocity_m_s,
        "k_tr_s_per_m": gr.friction_coefficient / gr.slip_velocity_m_s,
        "k_tr_mass": gr.friction_coefficient / gr.slip_velocity_m_s / p.mass_kg,
    }
    for base, name in POINT_VECTORS:
        vx, vy = (float(v) for v in p.geometry.vec(base, name))
        out[f"v_{base}{name}_x_m"], out[f"v_{base}{name}_y_m"] = vx, vy
    return out


def _signals() -> list[Assign]:
    out = [Assign(("G_x",), "x_G", "geometry"), Assign(("G_y",), "y_G", "geometry"),
           Assign(("c_rho",), "cos(rho)", "geometry"), Assign(("s_rho",), "sin(rho)", "geometry"),
           Assign(("c_psi",), "cos(psi)", "geometry"), Assign(("s_psi",), "sin(psi)", "geometry")]
    # Rocker/body points turn with rho about G; bogie points with psi about K.
    for names, base, c, sn in (((*BODY_POINTS, "D"), "G", "c_rho", "s_rho"), (BOGIE_POINTS, "K", "c_psi", "s_psi")):
        for name in names:
            vx, vy = f"v_{base}{name}_x_m", f"v_{base}{name}_y_m"
            out.append(Assign((f"d{name}x",), f"{c} * {vx} - {sn} * {vy}", "geometry"))
            out.append(Assign((f"d{name}y",), f"{sn} * {vx} + {c} * {vy}", "geometry"))
            out.append(Assign((f"{name}_x",), f"{base}_x + d{name}x", "geometry"))
            out.append(Assign((f"{name}_y",), f"{base}_y + d{name}y", "geometry"))
            out.append(Assign((f"lever_{name}x",), f"-d{name}y", "geometry"))
            out.append(Assign((f"lever_{name}y",), f"d{name}x", "geometry"))
    out.append(Assign(("over_beta",), "fmax(psi - rho - beta_hi_rad, 0.0) + fmin(psi - rho - beta_lo_rad, 0.0)",
                      "bogie stops"))
    for w in WHEELS:
        targets = tuple(f"{q}_{w}{k}" for k in SLOTS for q in ("dist", "nx", "ny"))
        out.append(Assign(targets, "", f"terrain contacts of {w}", call=("terrain_contact", (f"{w}_x", f"{w}_y"))))
        for k in SLOTS:
            c = f"{w}{k}"
            out.append(Assign((f"ca_{c}",), f"ny_{c}", f"contact angle at {w} ({k}): cos a"))
            out.append(Assign((f"sa_{c}",), f"-nx_{c}", f"contact angle at {w} ({k}): sin a"))
            out.append(Assign((f"pen_{c}",), f"fmax(wheel_radius_m - dist_{c}, 0.0)", f"penetration at {w} ({k})"))
            out.append(Assign((f"N_{c}",), f"-(e_gC{c} + e_gR{c})", f"normal force at {w} ({k})"))
    return out


def _spec(params: RoverParams) -> ModelSpec:
    """The signals, probes and stiff rates of the rover's equations: expressions of the parameters'
    names only, so the generated code is the same for every parameter value."""
    probes: dict[str, str] = {}
    for w in WHEELS:
        # Totals over the two contact slots; alpha, slip and penetration of the main contact.
        probes[f"N_{w}"] = f"N_{w}1 + N_{w}2"
        probes[f"T_{w}"] = f"e_tr{w}1 + e_tr{w}2"
        probes[f"slip_{w}"] = f"f_tr{w}1"
        probes[f"pen_{w}"] = f"fmax(pen_{w}1, pen_{w}2)"
        probes[f"alpha_{w}"] = f"atan2(sa_{w}1, ca_{w}1)"
        # Contact angle of the resultant normal force (both slots), 0 without contact.
        probes[f"alphaN_{w}"] = (f"atan2(-(N_{w}1 * nx_{w}1 + N_{w}2 * nx_{w}2), "
                                 f"N_{w}1 * ny_{w}1 + N_{w}2 * ny_{w}2 + 1e-12)")
        probes[f"N2_{w}"] = f"N_{w}2"
        probes[f"x_{w}"] = f"{w}_x"
        probes[f"y_{w}"] = f"{w}_y"
    for name in ("K", "D"):
        probes[f"x_{name}"] = f"{name}_x"
        probes[f"y_{name}"] = f"{name}_y"
    stiff = {}
    for w in WHEELS:
        stiff[f"I_L{w}"] = "rate_l_per_s"
        # Traction stiffness seen by the wheel: d(r T)/d(omega) = r^2 mu N / v_eps.
        stiff[f"I_w{w}"] = f"k_tr_wheel * (N_{w}1 + N_{w}2) / wheel_inertia_eq_kg_m2"
    # Traction stiffness seen by the body: sum_i mu N_i / v_eps along the contact tangents.
    cs = [f"{w}{k}" for w in WHEELS for k in SLOTS]
    stiff["I_mx"] = " + ".join(f"k_tr_mass * N_{c} * ca_{c} * ca_{c}" for c in cs)
    stiff["I_my"] = " + ".join(f"k_tr_mass * N_{c} * sa_{c} * sa_{c}" for c in cs)
    # Ground damping and traction stiffness about the bogie pivot and the body CoM: lever^2 c / J.

    def lever2(c: str, frm: str) -> str:
        lx = f"({c[0]}_x - wheel_radius_m * nx_{c} - {frm}_x)"
        ly = f"({c[0]}_y - wheel_radius_m * ny_{c} - {frm}_y)"
        return f"({lx} * {lx} + {ly} * {ly})"

    def rate(c: str) -> str:
        return f"(ground_c_n_s_per_m2 * pen_{c} + k_tr_s_per_m * N_{c})"

    # The bogie's end stop: its Hunt-Crossley damping c |over| on the relative rate psi_dot - rho_dot.
    # Explicit, it bounds the step to 2 J / (c |over|): 2 mrad of overshoot at 1 ms threw the bogie
    # off its stop, the rover into the air and the state to infinity.
    stop = "stop_c_nm_s_per_rad2 * fabs(over_beta)"
    stiff["I_bogie"] = " + ".join([f"{rate(c)} * {lever2(c, 'K')} / bogie_inertia_kg_m2"
                                   for c in cs if c[0] in ("A", "B")] + [f"{stop} / bogie_inertia_kg_m2"])
    stiff["I_J"] = " + ".join([f"{rate(c)} * {lever2(c, 'G')} / pitch_inertia_kg_m2" for c in cs]
                              + [f"{stop} / pitch_inertia_kg_m2"])
    return ModelSpec(inputs=INPUTS, signals=_signals(), probes=probes, stiff_rates=stiff,
                     parameters=model_parameters(params))


_STRUCTURE: dict[str, tuple[CompiledModel, str]] = {}
"""The generated rover equations and their C source, once per process (they hold no values)."""


def structure(params: RoverParams) -> tuple[CompiledModel, str]:
    """The rover's generated equations (bound to ``params``' values the first time) and C source,
    generated once per process: every later model only binds its parameter values and terrain."""
    if "planar" not in _STRUCTURE:
        spec = _spec(params)
        spec.externals = {"terrain_contact": terrain_contact_function(flat())}
        compiled = generate(build_graph(params), spec)
        source = c_source(compiled.equations, compiled.states, compiled.inputs, compiled.parameters,
                          terrain_contact_c() + "\n" + settle_c(), analytic_jacobian=True)
        _STRUCTURE["planar"] = (compiled, source)
    return _STRUCTURE["planar"]


def build_model(params: RoverParams, terrain: Terrain, native: bool | None = None) -> RoverModel:
    """The rover's equations for a parameter set and a terrain: generated (and compiled) once per
    process and model structure, then bound to the parameter values and the terrain.

    ``native``: the C engine (default: yes unless ROCKER_BOGIE_NATIVE=0); it falls back to
    Python when no C compiler works. The parameters and the terrain reach the C code as arrays, so
    the compiled library (cached on disk, :mod:`.bondgraph.native`) is the same for every run.
    """
    shared, source = structure(params)
    compiled = shared.bind(model_parameters(params), {"terrain_contact": terrain_contact_function(terrain)})
    if native is None:
        native = os.environ.get("ROCKER_BOGIE_NATIVE", "1") != "0"
    lib = None
    if native:
        lib = build_native(source, terrain_segments(terrain), list(compiled.parameters.values()))
    return RoverModel(params=params, terrain=terrain, compiled=compiled, native=lib)


def initial_state(model: RoverModel, pose_points: dict[str, np.ndarray], rho: float, psi: float,
                  sink_m: float = 0.0) -> np.ndarray:
    """State vector at rest in a pose (G position, rho, psi), lowered by ``sink_m``."""
    x = np.zeros(len(model.states))
    x[model.index("x_G")] = pose_points["G"][0]
    x[model.index("y_G")] = pose_points["G"][1] - sink_m
    x[model.index("rho")] = rho
    x[model.index("psi")] = psi
    return x
