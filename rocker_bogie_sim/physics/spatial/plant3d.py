"""The spatial rover's bond graph and its generated state equations (Python and C from one sequence).

Generalised velocities, each a 1-junction with its inertia (integral causality everywhere):

* ``1_Vx``, ``1_Vy``, ``1_Vz``: the body CoM velocity in the world frame (I = the rover's mass;
  Se = the weight on ``1_Vz``). States ``x_G``, ``y_G``, ``z_G``.
* ``1_wx``, ``1_wy``, ``1_wz``: the body's angular velocity in the body frame (I = the body's
  inertias; the two rockers' inertia about their axis adds 2 J_r to the pitch axis, see below).
  The **Euler junction structure**: three modulated gyrators ``MGY_x``, ``MGY_y``, ``MGY_z`` in a
  ring between them, with moduli the body's angular momenta h_x, h_y, h_z: they put -w x h on
  the three junctions and do no work. State ``theta_y`` integrates w_y (bookkeeping for the
  bogie angles; the orientation is the quaternion).
* ``1_d``: the differential's rate delta' (left rocker +delta' relative to the body, right
  -delta'). With rocker inertias J_r about their axes, the rockers' kinetic energy
  J_r/2 ((p + delta')^2 + (p - delta')^2) = J_r p^2 + J_r delta'^2 (p the body's pitch rate) has
  no cross term: 2 J_r goes to the body's pitch inertia and 2 J_r plus the differential's own
  inertia to ``1_d``. State ``delta``; end stops (C, R) on it, at ``joint_limits.rocker_rad``.
* ``1_psiL``, ``1_psiR``: each bogie's rate about the body's lateral axis (-Y), absolute (I = the
  bogie's inertia, as in the planar model). ``0_bL`` -> ``1_betaL``: beta' = psi' + w_y - delta'
  (right: + delta'), with the bogie end stops. States ``psi_L``, ``psi_R``: beta = psi + theta_y
  -+ delta.
* ``1_r{wheel}``: each wheel's spin relative to its link, driven by the planar model's motor
  (Se voltage -> 1_i (L, R) -> GY k_t -> 1_m -> TF 1/n -> 1_r, with its reflected inertia and
  gear losses). The motor acts on the relative coordinate, so its reaction on the link is in
  the equations as in Lagrange's with relative coordinates.
* ``1_s{corner}``: each corner's steering rate (I = the steering inertia); the servo is an Se:
  rate command = k_p (command - angle), clipped to the rate limit; torque = k_v (rate command -
  rate), clipped to the torque limit; a command beyond ``SERVO_OFF_RAD`` (``math.inf``) releases the
  servo (no torque).
* **Orientation**: a unit quaternion (w, x, y, z), states ``q0`` ... ``q3``. Its kinematics
  q' = q (x) (0, w) / 2 is a power-free sub-graph: per component a 0-junction summing
  rotation-modulated transformers from ``1_wx``, ``1_wy``, ``1_wz`` (moduli the quaternion's
  components / 2) and an Sf that pulls the norm back to 1 (lambda (1 - |q|^2) q_k), into a
  1-junction closed by a zero effort; the rotation matrix is of the normalised quaternion.

Contact (per wheel, one contact): the wheel is a disc in its steered plane; its contact point cp
is the lowest rim point under the terrain's normal n at cp (a fixed point, iterated from the
normal under the wheel centre, ``CONTACT_PASSES`` passes); the penetration is (h(cp) - cp_z) n_z.
The velocity of cp (of the wheel's material point there) along n, along the rolling direction l in the tangent plane and
along t = n x l, is a sum of **rotation-modulated transformers** from the generalised velocities
(the Jacobian of cp, computed from the geometry: ``0_n{w}``, ``0_l{w}``, ``0_t{w}``). On ``1_n``:
the planar model's unilateral spring and Hunt-Crossley damper; on ``1_l`` and ``1_t``: 2D
regularised Coulomb friction, the force mu N tanh(|s| / v_eps) against the slip vector s (on a
straight line exactly the planar law). Rolling resistance c N r tanh(w / eps) on the wheel's
absolute spin (``0_wa`` -> ``1_wa``: relative spin plus the link's rate about the axle).

On terrain with vertical faces or kinks (:func:`.section25d.has_edges`: steps, ditches, slopes,
oblique steps) the height field's contact does not see a wall: there each wheel has two contact
slots (``FACE_SLOTS``: the tags ``{w}`` and ``{w}2``) on the terrain's section in its plane
(:mod:`.section25d`, the planar model's contact on that polyline); the contact point is the rim
point c - r n and the rolling direction a x n. The normal row is the rate of the section distance d
(its gradient with respect to the wheel centre and heading, from ``terrain_sec``, times their rates:
:func:`_section_normal_row`), so that the normal force does the work the potential 1/2 k (r - d)^2 loses.
A second slot's Jacobian, frame and friction are computed only while it penetrates
(``when(pen, ...)``, :func:`_guarded`): without contact its forces are zero.
Smooth terrain keeps the one contact above.

Left out (documented): the links' and wheels' inertia about other axes than their own, the
wheel spins' gyroscopic coupling, the steering servo's reaction on its link; the rotation of
the contact point along the rim; on terrain with faces, the wheel's tilt about its heading.
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable
from dataclasses import dataclass

from ..bondgraph.codegen import Assign, CompiledModel, ModelSpec, generate
from ..bondgraph.core import BondGraph
from ..bondgraph.native import EngineChoice, NativeModel, build_native, c_source
from ..motor import reflected_inertia_kg_m2
from .kinematics3d import WHEELS3D
from .native25d import terrain25d_c
from .params3d import CORNERS, SIDE_SIGN, SIDES, Rover3DParams
from .section25d import check_section, has_edges, section_contact_c, section_contact_function
from .terrain25d import Terrain25D

QUATERNION_GAIN_1_S = 10.0
"""lambda of the quaternion's norm stabilisation q' += lambda (1 - |q|^2) q (1/s)."""
SERVO_OFF_RAD = 1000.0
"""A steering command beyond +-this (e.g. ``math.inf``) releases the servo: no torque, the wheel turns
freely about its steering axis (a controller disarmed or timed out)."""
INPUTS3D = (*(f"u_{w}" for w in WHEELS3D), *(f"steer_{c}" for c in CORNERS))
"""Inputs: armature voltages of the six motors (V), then the four commanded steering angles (rad)."""
AXES = ("x", "y", "z")
SMOOTH_SLOTS = ("",)
"""Contact slots' suffixes on smooth terrain: one contact per wheel."""
FACE_SLOTS = ("", "2")
"""On terrain with vertical faces: two per wheel (floor and edge, as the planar model's)."""
SECTION_WINDOW_RADII = 3.0
"""Half-width of the section window around a wheel centre, in wheel radii (section25d)."""
CONTACT_PASSES = 5
"""Passes of the contact point's fixed point (the lowest rim point under the normal there). On curved
ground the spring's energy follows the normal velocity only at the fixed point: with 2 passes the power
residual over rocks and a rough field is 2e-3 of the supply, with 5 passes 2e-5."""


def _r(v: float) -> str:
    return repr(float(v))


@dataclass
class SpatialModel(EngineChoice):
    """The compiled spatial model; ``rhs`` is the C engine when a compiler works."""

    params: Rover3DParams
    terrain: Terrain25D
    compiled: CompiledModel
    native: NativeModel | None = None


def _columns(wheel: str) -> list[str]:
    """The generalised-velocity junctions the contact point of ``wheel`` moves with."""
    side = wheel[1]
    cols = ["1_Vx", "1_Vy", "1_Vz", "1_wx", "1_wy", "1_wz", "1_d"]
    if wheel[0] in ("A", "B"):
        cols.append(f"1_psi{side}")
    if wheel in CORNERS:
        cols.append(f"1_s{wheel}")
    cols.append(f"1_r{wheel}")
    return cols


def build_graph3d(params: Rover3DParams, slots: tuple[str, ...] = SMOOTH_SLOTS) -> BondGraph:
    """The spatial rover's bond graph (module docstring); ``slots``: the contact slots' suffixes per wheel
    (one on smooth terrain, two on terrain with faces, :data:`FACE_SLOTS`)."""
    p = params
    pl = p.planar
    g = BondGraph()
    m = p.body.mass_kg
    jr = p.links.rocker_inertia_kg_m2
    inertia = {"x": p.body.roll_inertia_kg_m2, "y": p.body.pitch_inertia_kg_m2 + 2.0 * jr,
               "z": p.body.yaw_inertia_kg_m2}
    for a in AXES:
        g.add(f"1_V{a}", "1", doc=f"body CoM velocity along world {a.upper()} (m/s)", group="body")
        g.add(f"I_m{a}", "I", inertia=m, doc=f"rover mass {m} kg", group="body")
        g.bond(f"1_V{a}", f"I_m{a}")
        g.integrate(f"{a}_G", f"1_V{a}")
        g.add(f"1_w{a}", "1", doc=f"body angular velocity about body {a.upper()} (rad/s)", group="body")
        g.add(f"I_J{a}", "I", inertia=inertia[a], doc=f"body inertia about {a.upper()} (kg m^2)", group="body")
        g.bond(f"1_w{a}", f"I_J{a}")
    g.add("Se_weight", "Se", law=f"-{_r(m * pl.gravity_m_s2)}", doc="weight m g (N)", group="body")
    g.bond("Se_weight", "1_Vz")
    g.integrate("theta_y", "1_wy")
    # Euler junction structure: the ring x -> y -> z -> x of gyrators modulated by the momenta.
    for a, b, h in (("y", "z", "x"), ("z", "x", "y"), ("x", "y", "z")):
        g.add(f"MGY_{h}", "GY", modulus=f"p_I_J{h}", doc=f"Euler junction structure: h_{h} (N m s)", group="body")
        g.bond(f"1_w{a}", f"MGY_{h}")
        g.bond(f"MGY_{h}", f"1_w{b}")
    # Quaternion kinematics: q' = q (x) (0, w) / 2, a power-free sub-graph.
    qmat = {"0": (("-", "q1"), ("-", "q2"), ("-", "q3")), "1": (("+", "q0"), ("-", "q3"), ("+", "q2")),
            "2": (("+", "q3"), ("+", "q0"), ("-", "q1")), "3": (("-", "q2"), ("+", "q1"), ("+", "q0"))}
    for k, row in qmat.items():
        g.add(f"0_q{k}", "0", doc=f"quaternion component {k} rate (sum)", group="orientation")
        g.add(f"1_q{k}", "1", doc=f"quaternion component {k} rate (1/s)", group="orientation")
        for a, (sign, q) in zip(AXES, row, strict=True):
            g.add(f"MTF_q{k}{a}", "MTF", modulus=f"{'-' if sign == '-' else ''}0.5 * {q}",
                  doc=f"q' = q (x) (0, w) / 2: {sign}{q} / 2 from w_{a}", group="orientation")
            g.bond(f"1_w{a}", f"MTF_q{k}{a}")
            g.bond(f"MTF_q{k}{a}", f"0_q{k}")
        g.add(f"Sf_qn{k}", "Sf", law=f"{_r(QUATERNION_GAIN_1_S)} * (1.0 - qsq) * q{k}",
              doc="the quaternion's norm pulled back to 1", group="orientation")
        g.bond(f"Sf_qn{k}", f"0_q{k}")
        g.bond(f"0_q{k}", f"1_q{k}")
        g.add(f"Se_q{k}", "Se", law="0.0", doc="no effort: the quaternion's kinematics carry no power",
              group="orientation")
        g.bond(f"Se_q{k}", f"1_q{k}")
        g.integrate(f"q{k}", f"1_q{k}")
    # Differential and its end stops.
    lk = pl.links
    g.add("1_d", "1", doc="differential rate delta' (rad/s)", group="differential")
    g.add("I_diff", "I", inertia=p.links.differential_inertia_kg_m2 + 2.0 * jr,
          doc="differential + rockers' relative inertia (kg m^2)", group="differential")
    g.bond("1_d", "I_diff")
    g.integrate("delta", "1_d")
    stop_k, stop_c = lk.bogie_stop_stiffness_nm_per_rad, lk.bogie_stop_damping_nm_s_per_rad2
    g.add("C_dstop", "C", law=f"{_r(stop_k)} * over_delta", energy=f"0.5 * {_r(stop_k)} * over_delta * over_delta",
          doc="differential end stops (N m/rad)", group="differential")
    g.add("R_dstop", "R", law=f"{_r(stop_c)} * fabs(over_delta) * f", doc="differential stops: Hunt-Crossley",
          group="differential")
    g.bond("1_d", "C_dstop")
    g.bond("1_d", "R_dstop")
    # Bogies: absolute axial rate, relative angle with end stops.
    for s in SIDES:
        grp = f"bogie_{s}"
        g.add(f"1_psi{s}", "1", doc=f"bogie {s} rate about the body's -Y, absolute (rad/s)", group=grp)
        g.add(f"I_bogie{s}", "I", inertia=lk.bogie_inertia_kg_m2, doc="bogie inertia about K (kg m^2)", group=grp)
        g.bond(f"1_psi{s}", f"I_bogie{s}")
        g.integrate(f"psi_{s}", f"1_psi{s}")
        g.add(f"0_b{s}", "0", doc=f"bogie {s} joint torque (common effort)", group=grp)
        g.add(f"1_beta{s}", "1", doc=f"bogie {s} relative rate beta' (rad/s)", group=grp)
        g.bond(f"1_psi{s}", f"0_b{s}")
        g.bond("1_wy", f"0_b{s}")
        if s == "L":
            g.bond(f"0_b{s}", "1_d")
        else:
            g.bond("1_d", f"0_b{s}")
        g.bond(f"0_b{s}", f"1_beta{s}")
        g.add(f"C_stop{s}", "C", law=f"{_r(stop_k)} * over_beta{s}",
              energy=f"0.5 * {_r(stop_k)} * over_beta{s} * over_beta{s}", doc="bogie end stops", group=grp)
        g.add(f"R_stop{s}", "R", law=f"{_r(stop_c)} * fabs(over_beta{s}) * f", doc="bogie stops: Hunt-Crossley",
              group=grp)
        g.bond(f"1_beta{s}", f"C_stop{s}")
        g.bond(f"1_beta{s}", f"R_stop{s}")
    # Corner steering servos.
    st = p.steering
    for c in CORNERS:
        grp = f"steer_{c}"
        g.add(f"1_s{c}", "1", doc=f"steering rate of {c} (rad/s)", group=grp)
        g.add(f"I_s{c}", "I", inertia=st.steer_inertia_kg_m2, doc="steering inertia (kg m^2)", group=grp)
        g.bond(f"1_s{c}", f"I_s{c}")
        g.integrate(f"sigma_{c}", f"1_s{c}")
        g.add(f"Se_servo{c}", "Se", law=f"tau_servo_{c}", doc="steering servo torque (N m)", group=grp)
        g.bond(f"Se_servo{c}", f"1_s{c}")
    # Wheels: motor, rolling resistance, contact.
    mo = pl.motor
    gr = pl.ground
    n_gear = mo.gear_ratio
    j_eq = reflected_inertia_kg_m2(pl)
    eps_w = gr.wheel_speed_rad_s
    for w in WHEELS3D:
        mg = f"motor_{w}"
        g.add(f"1_r{w}", "1", doc=f"wheel {w} spin relative to its link (rad/s)", group=mg)
        g.add(f"I_w{w}", "I", inertia=j_eq, doc="wheel + reflected rotor inertia (kg m^2)", group=mg)
        g.bond(f"1_r{w}", f"I_w{w}")
        g.integrate(f"theta_{w}", f"1_r{w}")
        loss = f"{_r((1.0 - mo.gear_efficiency) * n_gear * mo.torque_constant_nm_per_a)} * fabs(p_I_L{w} / " \
               f"{_r(mo.inductance_h)})"
        g.add(f"R_gear{w}", "R", law=f"({_r(n_gear * mo.coulomb_friction_nm)} + {loss}) * tanh(f / {_r(eps_w)})",
              doc="motor Coulomb friction and gear losses", group=mg)
        g.bond(f"1_r{w}", f"R_gear{w}")
        g.add(f"Se_u{w}", "Se", law=f"u_{w}", doc=f"armature voltage of motor {w} (V)", group=mg)
        g.add(f"1_i{w}", "1", doc=f"armature current of motor {w} (A)", group=mg)
        g.add(f"I_L{w}", "I", inertia=mo.inductance_h, doc="armature inductance (H)", group=mg)
        g.add(f"R_a{w}", "R", law=f"{_r(mo.resistance_ohm)} * f", doc="armature resistance (ohm)", group=mg)
        g.add(f"GY_k{w}", "GY", modulus=_r(mo.torque_constant_nm_per_a), doc="torque constant", group=mg)
        g.add(f"1_m{w}", "1", doc=f"motor {w} shaft speed (rad/s)", group=mg)
        g.add(f"TF_n{w}", "TF", modulus=_r(1.0 / n_gear), doc=f"gear ratio {n_gear:g}:1", group=mg)
        for a, b in ((f"Se_u{w}", f"1_i{w}"), (f"1_i{w}", f"I_L{w}"), (f"1_i{w}", f"R_a{w}"),
                     (f"1_i{w}", f"GY_k{w}"), (f"GY_k{w}", f"1_m{w}"), (f"1_m{w}", f"TF_n{w}"),
                     (f"TF_n{w}", f"1_r{w}")):
            g.bond(a, b)
        # Rolling resistance on the absolute spin: relative spin + the link's rate about the axle.
        g.add(f"0_wa{w}", "0", doc=f"rolling-resistance torque at {w} (common effort)", group=mg)
        g.add(f"1_wa{w}", "1", doc=f"wheel {w} absolute spin about its axle (rad/s)", group=mg)
        g.bond(f"1_r{w}", f"0_wa{w}")
        for j in _axle_columns(w):
            g.add(f"MTF_wa{w}{j}", "MTF", modulus=f"wa_{w}_{j[2:]}", doc="link rate about the axle", group=mg)
            g.bond(j, f"MTF_wa{w}{j}")
            g.bond(f"MTF_wa{w}{j}", f"0_wa{w}")
        g.bond(f"0_wa{w}", f"1_wa{w}")
        c_roll = _r(gr.rolling_resistance * pl.wheel_radius_m)
        g.add(f"R_roll{w}", "R", law=f"{c_roll} * {_n_total(w, slots)} * tanh(f / {_r(eps_w)})",
              doc=f"rolling resistance {gr.rolling_resistance:g} N r", group=mg)
        g.bond(f"1_wa{w}", f"R_roll{w}")
        cg = f"ground_{w}"
        for slot in slots:
            c = w + slot  # the contact's tag: the wheel, then the slot's suffix
            for d in ("n", "l", "t"):
                g.add(f"0_{d}{c}", "0", doc=f"contact force at {c} along {d} (common effort)", group=cg)
                g.add(f"1_{d}{c}", "1", doc=f"contact-point velocity of {c} along {d} (m/s)", group=cg)
                for j in _columns(w):
                    g.add(f"MTF_{d}{c}{j}", "MTF", modulus=f"J{d}_{c}_{j[2:]}", doc=f"d(v_cp . {d})/d({j})",
                          group=cg)
                    g.bond(j, f"MTF_{d}{c}{j}")
                    g.bond(f"MTF_{d}{c}{j}", f"0_{d}{c}")
                g.bond(f"0_{d}{c}", f"1_{d}{c}")
            g.add(f"C_ground{c}", "C", law=f"-{_r(gr.stiffness_n_per_m)} * pen_{c}",
                  energy=f"0.5 * {_r(gr.stiffness_n_per_m)} * pen_{c} * pen_{c}", doc="ground stiffness", group=cg)
            g.add(f"R_ground{c}", "R",
                  law=f"fmin({_r(gr.damping_n_s_per_m2)} * pen_{c} * f, {_r(gr.stiffness_n_per_m)} * pen_{c})",
                  doc="ground Hunt-Crossley damping (never pulls)", group=cg)
            g.bond(f"1_n{c}", f"C_ground{c}", name=f"gC{c}")
            g.bond(f"1_n{c}", f"R_ground{c}", name=f"gR{c}")
            mu, v_eps = gr.friction_coefficient, gr.slip_velocity_m_s
            for d in ("l", "t"):
                g.add(f"R_tr{d}{c}", "R",
                      law=_guarded(c, slots, f"{_r(mu)} * N_{c} * tanh(S_{c} / {_r(v_eps)}) * f / S_{c}"),
                      doc="2D regularised Coulomb friction on the slip vector", group=cg)
                g.bond(f"1_{d}{c}", f"R_tr{d}{c}", name=f"tr{d}{c}")
    return g


def _guarded(contact: str, slots: tuple[str, ...], expr: str) -> str:
    """``expr`` of a contact, computed only while the contact penetrates when it is a wheel's second
    slot (:data:`FACE_SLOTS`: mostly without contact; without penetration its normal force, its
    friction and so every term its Jacobian multiplies are zero, so its Jacobian and frame are not
    needed): ``when(pen, expr)``, 0.0 otherwise. The first slot's are always computed (its slip
    velocity is an output)."""
    if len(slots) > 1 and contact.endswith(slots[1:]):
        return f"when(pen_{contact}, {expr})"
    return expr


def _n_total(wheel: str, slots: tuple[str, ...]) -> str:
    """The wheel's normal force over its contact slots (an expression)."""
    if len(slots) == 1:
        return f"N_{wheel}{slots[0]}"
    return "(" + " + ".join(f"N_{wheel}{q}" for q in slots) + ")"


def _axle_columns(wheel: str) -> list[str]:
    """The link-rate junctions of the wheel's link about its axle."""
    if wheel[0] in ("A", "B"):
        return ["1_wx", "1_wz", f"1_psi{wheel[1]}"]
    return ["1_wx", "1_wy", "1_wz", "1_d"]


def _rot_y_planar(c: str, s: str, v: tuple[str, ...]) -> tuple[str, ...]:
    """Py(angle) v as expressions (rotation about -Y: (c vx - s vz, vy, s vx + c vz))."""
    return (f"({c} * {v[0]} - {s} * {v[2]})", v[1], f"({s} * {v[0]} + {c} * {v[2]})")


def _signals(params: Rover3DParams, slots: tuple[str, ...] = ("",)) -> list[Assign]:
    p = params
    faces = len(slots) > 1
    geom = p.planar.geometry
    r = p.planar.wheel_radius_m
    out: list[Assign] = []

    def a(name: str, expr: str, origin: str) -> None:
        out.append(Assign((name,), expr, origin))

    def ag(contact: str) -> Callable[[str, str, str], None]:
        """``a`` for the contact's Jacobian and frame (:func:`_guarded`)."""
        def assign(name: str, expr: str, origin: str) -> None:
            a(name, _guarded(contact, slots, expr), origin)
        return assign

    def set_vec_g(contact: str, name: str, e: tuple[str, ...], origin: str) -> None:
        for axis, expr in zip(AXES, e, strict=True):
            ag(contact)(f"{name}_{axis}", expr, origin)

    a("qsq", "q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3", "quaternion")
    a("qinv", "1.0 / sqrt(qsq)", "quaternion")
    for k in range(4):
        a(f"a{k}", f"q{k} * qinv", "quaternion (normalised)")
    rm = {"R00": "1.0 - 2.0 * (a2 * a2 + a3 * a3)", "R01": "2.0 * (a1 * a2 - a0 * a3)",
          "R02": "2.0 * (a1 * a3 + a0 * a2)", "R10": "2.0 * (a1 * a2 + a0 * a3)",
          "R11": "1.0 - 2.0 * (a1 * a1 + a3 * a3)", "R12": "2.0 * (a2 * a3 - a0 * a1)",
          "R20": "2.0 * (a1 * a3 - a0 * a2)", "R21": "2.0 * (a2 * a3 + a0 * a1)",
          "R22": "1.0 - 2.0 * (a1 * a1 + a2 * a2)"}
    for name, expr in rm.items():
        a(name, expr, "rotation body -> world")
    lo, hi = p.planar.limits.rocker_rad
    a("over_delta", f"fmax(delta - {_r(hi)}, 0.0) + fmin(delta - {_r(lo)}, 0.0)", "differential stops")
    blo, bhi = p.planar.limits.bogie_rad
    st = p.steering
    for c in CORNERS:
        rate_cmd = (f"fmax(-{_r(st.rate_limit_rad_s)}, fmin({_r(st.rate_limit_rad_s)}, "
                    f"{_r(st.position_gain_1_per_s)} * (steer_{c} - sigma_{c})))")
        a(f"tau_servo_{c}", f"when({_r(SERVO_OFF_RAD)} - fabs(steer_{c}), fmax(-{_r(st.torque_limit_nm)}, "
          f"fmin({_r(st.torque_limit_nm)}, {_r(st.velocity_gain_nm_s_per_rad)} * ({rate_cmd} - p_I_s{c} / "
          f"{_r(st.steer_inertia_kg_m2)}))))", f"steering servo {c} (released: no torque)")

    def vec(name: str) -> tuple[str, ...]:
        return (f"{name}_x", f"{name}_y", f"{name}_z")

    def set_vec(name: str, e: tuple[str, ...], origin: str) -> None:
        for axis, expr in zip(AXES, e, strict=True):
            a(f"{name}_{axis}", expr, origin)

    def dot(u: tuple[str, ...], v: tuple[str, ...]) -> str:
        return f"({u[0]} * {v[0]} + {u[1]} * {v[1]} + {u[2]} * {v[2]})"

    def cross_dot(d: tuple[str, ...], e: tuple[str, ...], v: tuple[str, ...]) -> str:
        """d . (e x v)."""
        cx = f"({e[1]} * {v[2]} - {e[2]} * {v[1]})"
        cy = f"({e[2]} * {v[0]} - {e[0]} * {v[2]})"
        cz = f"({e[0]} * {v[1]} - {e[1]} * {v[0]})"
        return f"({d[0]} * {cx} + {d[1]} * {cy} + {d[2]} * {cz})"

    def to_world(v: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(f"(R{i}0 * ({v[0]}) + R{i}1 * ({v[1]}) + R{i}2 * ({v[2]}))" for i in range(3))

    def to_body(v: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(f"(R0{i} * ({v[0]}) + R1{i} * ({v[1]}) + R2{i} * ({v[2]}))" for i in range(3))

    ey = ("0.0", "1.0", "0.0")
    for s in SIDES:
        sg = SIDE_SIGN[s]
        y = _r(sg * p.half_track_m)
        a(f"beta{s}", f"psi_{s} + theta_y {'-' if sg > 0 else '+'} delta", f"bogie {s} relative angle")
        a(f"over_beta{s}", f"fmax(beta{s} - {_r(bhi)}, 0.0) + fmin(beta{s} - {_r(blo)}, 0.0)", f"bogie {s} stops")
        a(f"cr{s}", f"cos({_r(sg)} * delta)", f"rocker {s}")
        a(f"sr{s}", f"sin({_r(sg)} * delta)", f"rocker {s}")
        a(f"cb{s}", f"cos(psi_{s} + theta_y)", f"bogie {s} (relative to the body)")
        a(f"sb{s}", f"sin(psi_{s} + theta_y)", f"bogie {s} (relative to the body)")
        d0 = geom.vec("G", "D")
        set_vec(f"D{s}", (_r(d0[0]), y, _r(d0[1])), f"rocker pivot D{s} (body frame)")
        for name in ("K", "C"):
            v = geom.vec("D", name)
            rv = _rot_y_planar(f"cr{s}", f"sr{s}", (_r(v[0]), "0.0", _r(v[1])))
            set_vec(f"{name}{s}", (f"D{s}_x + {rv[0]}", y, f"D{s}_z + {rv[2]}"),
                    f"{name}{s} on the rocker (body frame)")
        for name in ("A", "B"):
            v = geom.vec("K", name)
            rv = _rot_y_planar(f"cb{s}", f"sb{s}", (_r(v[0]), "0.0", _r(v[1])))
            set_vec(f"{name}{s}", (f"K{s}_x + {rv[0]}", y, f"K{s}_z + {rv[2]}"), f"{name}{s} on the bogie (body frame)")
    for w in WHEELS3D:
        s = w[1]
        sg = SIDE_SIGN[s]
        cl, sl = (f"cb{s}", f"sb{s}") if w[0] in ("A", "B") else (f"cr{s}", f"sr{s}")
        if w in CORNERS:
            a(f"cs_{w}", f"cos(sigma_{w})", f"steering {w}")
            a(f"ss_{w}", f"sin(sigma_{w})", f"steering {w}")
            head = _rot_y_planar(cl, sl, (f"cs_{w}", f"ss_{w}", "0.0"))
            axle = _rot_y_planar(cl, sl, (f"(-ss_{w})", f"cs_{w}", "0.0"))
        else:
            head = _rot_y_planar(cl, sl, ("1.0", "0.0", "0.0"))
            axle = ("0.0", "1.0", "0.0")
        set_vec(f"hb_{w}", head, f"rolling direction of {w} (body frame)")
        set_vec(f"ab_{w}", axle, f"axle of {w} (body frame)")
        set_vec(f"kb_{w}", _rot_y_planar(cl, sl, ("0.0", "0.0", "1.0")), f"steering axis of {w} (body frame)")
        cb = vec(w)
        set_vec(f"c_{w}", tuple(f"{g_} + {e}" for g_, e in zip(("x_G", "y_G", "z_G"), to_world(cb), strict=True)),
                f"wheel centre {w} (world)")
        set_vec(f"aw_{w}", to_world(vec(f"ab_{w}")), f"axle of {w} (world)")
        set_vec(f"hw_{w}", to_world(vec(f"hb_{w}")), f"rolling direction of {w} (world)")
        aw = vec(f"aw_{w}")
        if faces:
            # The section of the terrain in the wheel's plane (section25d): two slots, each the
            # distance from the centre and the 3D normal; the contact point is the rim point
            # c - r n, the rolling direction the wheel plane's tangent a x n.
            targets = tuple(f"{q}_{w}{slot}" for slot in slots
                            for q in ("dsec", "nx", "ny", "nz", "gx", "gy", "gz", "gpsi"))
            out.append(Assign(targets, "", f"terrain section at {w}",
                              call=("terrain_sec", (f"c_{w}_x", f"c_{w}_y", f"c_{w}_z", aw[1], f"(-{aw[0]})",
                                                    _r(SECTION_WINDOW_RADII * r)))))
            for slot in slots:
                c = w + slot
                n = (f"nx_{c}", f"ny_{c}", f"nz_{c}")
                a(f"pen_{c}", f"fmax({_r(r)} - dsec_{c}, 0.0)", f"penetration of {c}")
                set_vec(f"cp_{c}", tuple(f"c_{w}_{ax} - {_r(r)} * {n[i]}" for i, ax in enumerate(AXES)),
                        f"contact point of {c} (world)")
                set_vec_g(c, f"lr_{c}", (f"({aw[1]} * {n[2]} - {aw[2]} * {n[1]})",
                                         f"({aw[2]} * {n[0]} - {aw[0]} * {n[2]})",
                                         f"({aw[0]} * {n[1]} - {aw[1]} * {n[0]})"), f"contact frame of {c}")
                _contact_frame(a, ag(c), vec, dot, c)
        else:
            # The lowest rim point under the terrain's normal: a fixed point, iterated from the normal
            # under the centre; height and normal at the last point.
            where = (f"c_{w}_x", f"c_{w}_y")
            for it in range(CONTACT_PASSES):
                out.append(Assign((f"h{it}_{w}", f"n{it}x_{w}", f"n{it}y_{w}", f"n{it}z_{w}"), "",
                                  f"terrain at {w} ({it})", call=("terrain_hn", where)))
                n0 = (f"n{it}x_{w}", f"n{it}y_{w}", f"n{it}z_{w}")
                a(f"na{it}_{w}", dot(n0, aw), f"contact of {w}")
                set_vec(f"u{it}_{w}", tuple(f"{n0[i]} - na{it}_{w} * {aw[i]}" for i in range(3)),
                        f"contact of {w}")
                a(f"ui{it}_{w}", f"{_r(r)} / sqrt({dot(vec(f'u{it}_{w}'), vec(f'u{it}_{w}'))})", f"contact of {w}")
                set_vec(f"cp{it}_{w}", tuple(f"c_{w}_{ax} - ui{it}_{w} * u{it}_{w}_{ax}" for ax in AXES),
                        f"contact point of {w} (pass {it})")
                where = (f"cp{it}_{w}_x", f"cp{it}_{w}_y")
            set_vec(f"cp_{w}", vec(f"cp{CONTACT_PASSES - 1}_{w}"), f"contact point of {w} (world)")
            out.append(Assign((f"h_{w}", f"nx_{w}", f"ny_{w}", f"nz_{w}"), "", f"terrain at the contact of {w}",
                              call=("terrain_hn", (f"cp_{w}_x", f"cp_{w}_y"))))
            n = (f"nx_{w}", f"ny_{w}", f"nz_{w}")
            a(f"pen_{w}", f"fmax((h_{w} - cp_{w}_z) * nz_{w}, 0.0)", f"penetration of {w}")
            a(f"hn_{w}", dot(vec(f"hw_{w}"), n), f"contact frame of {w}")
            set_vec(f"lr_{w}", tuple(f"hw_{w}_{ax} - hn_{w} * n{ax}_{w}" for ax in AXES),
                    f"contact frame of {w}")
            _contact_frame(a, a, vec, dot, w)
        K = vec(f"K{s}")
        D = vec(f"D{s}")
        on_bogie = w[0] in ("A", "B")
        if faces:
            # The heading's rate about z per unit rate of the link about a body axis e:
            # (z_b . e - a_z (a_b . e)) / (1 - a_z^2), z_b = R^T z, a_z = z_b . a_b the axle's world z.
            a(f"hk_{w}", f"1.0 / ({aw[0]} * {aw[0]} + {aw[1]} * {aw[1]})", f"heading rate of {w}")
            ab = vec(f"ab_{w}")
            for k, ax in enumerate(AXES):
                a(f"hr_{w}_{ax}", f"(R2{k} - {aw[2]} * {ab[k]}) * hk_{w}", f"heading rate of {w} per link rate")
            if w in CORNERS:
                kw = to_world(vec(f"kb_{w}"))
                a(f"hr_{w}_s", f"{kw[2]} * hk_{w}", f"heading rate of {w} per steering rate")
        for slot in slots:
            c = w + slot
            a_c = ag(c)
            # Body-frame vectors: the contact point from G, from the wheel centre.
            rel = tuple(f"cp_{c}_{ax} - {g_}" for ax, g_ in zip(AXES, ("x_G", "y_G", "z_G"), strict=True))
            set_vec_g(c, f"pb_{c}", to_body(rel), f"contact point of {c} from G (body frame)")
            pb = vec(f"pb_{c}")
            set_vec_g(c, f"pc_{c}", tuple(f"pb_{c}_{ax} - {w}_{ax}" for ax in AXES),
                      f"contact from the centre of {c} (body)")
            pc = vec(f"pc_{c}")
            if faces:
                _section_normal_row(a_c, vec, to_body, cross_dot, w, c, sg, on_bogie, K, D)
            for d in (("l", "t") if faces else ("n", "l", "t")):
                dw3 = tuple(f"n{ax}_{c}" for ax in AXES) if d == "n" else tuple(f"{d}_{c}_{ax}" for ax in AXES)
                for ax, comp in zip(AXES, dw3, strict=True):
                    a_c(f"J{d}_{c}_V{ax}", comp, f"Jacobian of {c} along {d}")
                set_vec_g(c, f"db{d}_{c}", to_body(dw3), f"direction {d} of {c} (body frame)")
                db = vec(f"db{d}_{c}")
                a_c(f"J{d}_{c}_wx", cross_dot(db, ("1.0", "0.0", "0.0"), pb), f"Jacobian of {c} along {d}")
                a_c(f"J{d}_{c}_wz", cross_dot(db, ("0.0", "0.0", "1.0"), pb), f"Jacobian of {c} along {d}")
                if on_bogie:
                    a_c(f"J{d}_{c}_wy", cross_dot(db, ey, K), f"Jacobian of {c} along {d}")
                    kd = tuple(f"({K[i]} - {D[i]})" for i in range(3))
                    a_c(f"J{d}_{c}_d", f"{_r(-sg)} * {cross_dot(db, ey, kd)}", f"Jacobian of {c} along {d}")
                    pk = tuple(f"({pb[i]} - {K[i]})" for i in range(3))
                    a_c(f"J{d}_{c}_psi{s}", f"-{cross_dot(db, ey, pk)}", f"Jacobian of {c} along {d}")
                else:
                    a_c(f"J{d}_{c}_wy", cross_dot(db, ey, pb), f"Jacobian of {c} along {d}")
                    pd = tuple(f"({pb[i]} - {D[i]})" for i in range(3))
                    a_c(f"J{d}_{c}_d", f"{_r(-sg)} * {cross_dot(db, ey, pd)}", f"Jacobian of {c} along {d}")
                if w in CORNERS:
                    a_c(f"J{d}_{c}_s{w}", cross_dot(db, vec(f"kb_{w}"), pc), f"Jacobian of {c} along {d}")
                a_c(f"J{d}_{c}_r{w}", cross_dot(db, vec(f"ab_{w}"), pc), f"Jacobian of {c} along {d}")
        ab = vec(f"ab_{w}")
        a(f"wa_{w}_wx", ab[0], f"link rate about the axle of {w}")
        a(f"wa_{w}_wz", ab[2], f"link rate about the axle of {w}")
        if on_bogie:
            a(f"wa_{w}_psi{s}", f"-{ab[1]}", f"link rate about the axle of {w}")
        else:
            a(f"wa_{w}_wy", ab[1], f"link rate about the axle of {w}")
            a(f"wa_{w}_d", f"{_r(-sg)} * {ab[1]}", f"link rate about the axle of {w}")
    return out


def _section_normal_row(a_c: Callable[[str, str, str], None], vec: Callable[[str], tuple[str, ...]],
                        to_body: Callable[[tuple[str, ...]], tuple[str, ...]], cross_dot: Callable[..., str], w: str,
                        c: str, sg: float, on_bogie: bool, K: tuple[str, ...], D: tuple[str, ...]) -> None:
    """The normal row of a section contact ``c`` of wheel ``w``: the rate of the section distance d, the
    gradient of d (``g*_{c}`` from ``terrain_sec``) with respect to the wheel centre times the centre's
    velocity, plus d/dpsi times the heading's rate. The contact's potential 1/2 k (r - d)^2 is a function
    of the configuration, and the normal force does its gradient's work: energy-consistent however the
    wheel is turned against the section (docs/spatial.md). The spin does not move d."""
    ey = ("0.0", "1.0", "0.0")
    g = (f"gx_{c}", f"gy_{c}", f"gz_{c}")
    for ax in AXES:
        a_c(f"Jn_{c}_V{ax}", f"g{ax}_{c}", f"Jacobian of {c} along n")
    gb = tuple(f"dbg_{c}_{ax}" for ax in AXES)
    for ax, expr in zip(AXES, to_body(g), strict=True):
        a_c(f"dbg_{c}_{ax}", expr, f"gradient of the section distance of {c} (body frame)")
    centre = vec(w)
    hp = f"gpsi_{c}"
    a_c(f"Jn_{c}_wx", f"{cross_dot(gb, ('1.0', '0.0', '0.0'), centre)} + {hp} * hr_{w}_x", f"Jacobian of {c} along n")
    a_c(f"Jn_{c}_wz", f"{cross_dot(gb, ('0.0', '0.0', '1.0'), centre)} + {hp} * hr_{w}_z", f"Jacobian of {c} along n")
    s = w[1]
    if on_bogie:  # the bogie's orientation is absolute about the axle's line: wy and the differential move K only
        a_c(f"Jn_{c}_wy", cross_dot(gb, ey, K), f"Jacobian of {c} along n")
        kd = tuple(f"({K[i]} - {D[i]})" for i in range(3))
        a_c(f"Jn_{c}_d", f"{_r(-sg)} * {cross_dot(gb, ey, kd)}", f"Jacobian of {c} along n")
        pk = tuple(f"({centre[i]} - {K[i]})" for i in range(3))
        a_c(f"Jn_{c}_psi{s}", f"-{cross_dot(gb, ey, pk)} - {hp} * hr_{w}_y", f"Jacobian of {c} along n")
    else:
        a_c(f"Jn_{c}_wy", f"{cross_dot(gb, ey, centre)} + {hp} * hr_{w}_y", f"Jacobian of {c} along n")
        pd = tuple(f"({centre[i]} - {D[i]})" for i in range(3))
        a_c(f"Jn_{c}_d", f"{_r(-sg)} * ({cross_dot(gb, ey, pd)} + {hp} * hr_{w}_y)", f"Jacobian of {c} along n")
    if w in CORNERS:
        a_c(f"Jn_{c}_s{w}", f"{hp} * hr_{w}_s", f"Jacobian of {c} along n")
    a_c(f"Jn_{c}_r{w}", "0.0", f"Jacobian of {c} along n")


def _contact_frame(a: Callable[[str, str, str], None], ag: Callable[[str, str, str], None],
                   vec: Callable[[str], tuple[str, ...]], dot: Callable[..., str], c: str) -> None:
    """Normal force, the unit rolling direction l (from ``lr_{c}``), t = n x l and the slip speed of contact ``c``
    (``ag`` assigns the frame, :func:`_guarded`)."""
    a(f"N_{c}", f"-(e_gC{c} + e_gR{c})", f"normal force at {c}")
    ag(f"li_{c}", f"1.0 / sqrt({dot(vec(f'lr_{c}'), vec(f'lr_{c}'))})", f"contact frame of {c}")
    for ax in AXES:
        ag(f"l_{c}_{ax}", f"lr_{c}_{ax} * li_{c}", f"rolling direction in the tangent plane at {c}")
    n = (f"nx_{c}", f"ny_{c}", f"nz_{c}")
    lv = vec(f"l_{c}")
    for ax, expr in zip(AXES, (f"({n[1]} * {lv[2]} - {n[2]} * {lv[1]})", f"({n[2]} * {lv[0]} - {n[0]} * {lv[2]})",
                               f"({n[0]} * {lv[1]} - {n[1]} * {lv[0]})"), strict=True):
        ag(f"t_{c}_{ax}", expr, f"lateral direction at {c}")
    a(f"S_{c}", f"sqrt(f_trl{c} * f_trl{c} + f_trt{c} * f_trt{c} + 1e-24)", f"slip speed at {c}")


def terrain_hn_function(terrain: Terrain25D) -> Callable[[float, float], tuple[float, float, float, float]]:
    """(h, n_x, n_y, n_z) at (x, y), for the generated Python (the C calls terrain25d_normal)."""
    def hn(x: float, y: float) -> tuple[float, float, float, float]:
        h, hx, hy = terrain.evaluate(x, y)
        inv = 1.0 / math.sqrt(1.0 + float(hx) * float(hx) + float(hy) * float(hy))
        return float(h), -float(hx) * inv, -float(hy) * inv, inv
    return hn


def terrain_hn_c() -> str:
    """The C of the generated model's terrain query: terrain25d.c and its (T, nT, x, y, out) wrapper."""
    return (terrain25d_c() + "\nstatic void terrain_hn(const double* T, int nT, double x, double y, double* o) {\n"
            "    (void)nT;\n    terrain25d_normal(T, x, y, o);\n}\n")


def stiff_rates3d(params: Rover3DParams, slots: tuple[str, ...] = ("",)) -> dict[str, str]:
    """-d(p')/d(p) estimates of the stiff momenta, for the fixed-step semi-implicit stepper (as the planar
    model's): the contacts' damping c pen and traction stiffness mu N / v_eps over each inertia, with the
    squared lever arm of the contact point for the rotations (upper bounds: a little extra damping)."""
    p = params
    pl = p.planar
    gr = pl.ground
    k_tr = gr.friction_coefficient / gr.slip_velocity_m_s
    c_hc = gr.damping_n_s_per_m2
    r = pl.wheel_radius_m
    j_eq = reflected_inertia_kg_m2(pl)

    def rate(w: str) -> str:
        return f"({_r(c_hc)} * pen_{w} + {_r(k_tr)} * N_{w})"

    def lever2(w: str, frm: tuple[str, str, str] | None) -> str:
        parts = [f"(pb_{w}_{ax} - {frm[i]})" if frm else f"pb_{w}_{ax}" for i, ax in enumerate(AXES)]
        return "(" + " + ".join(f"{q} * {q}" for q in parts) + ")"

    contacts = [w + q for w in WHEELS3D for q in slots]
    stiff: dict[str, str] = {}
    for ax in AXES:
        stiff[f"I_m{ax}"] = " + ".join(f"{rate(w)} / {_r(p.body.mass_kg)}" for w in contacts)
    inertia = {"x": p.body.roll_inertia_kg_m2, "y": p.body.pitch_inertia_kg_m2 + 2.0 * p.links.rocker_inertia_kg_m2,
               "z": p.body.yaw_inertia_kg_m2}
    for ax in AXES:
        stiff[f"I_J{ax}"] = " + ".join(f"{rate(w)} * {lever2(w, None)} / {_r(inertia[ax])}" for w in contacts)
    i_diff = p.links.differential_inertia_kg_m2 + 2.0 * p.links.rocker_inertia_kg_m2
    stiff["I_diff"] = " + ".join(f"{rate(w)} * {lever2(w, (f'D{w[1]}_x', f'D{w[1]}_y', f'D{w[1]}_z'))} / {_r(i_diff)}"
                                 for w in contacts)
    for s in SIDES:
        stiff[f"I_bogie{s}"] = " + ".join(
            f"{rate(w)} * {lever2(w, (f'K{s}_x', f'K{s}_y', f'K{s}_z'))} / {_r(pl.links.bogie_inertia_kg_m2)}"
            for w in contacts if w[1] == s and w[0] in ("A", "B"))
    for w in WHEELS3D:
        stiff[f"I_w{w}"] = f"{_r(r * r * k_tr)} * {_n_total(w, slots)} / {_r(j_eq)}"
        stiff[f"I_L{w}"] = _r(pl.motor.resistance_ohm / pl.motor.inductance_h)
    for c in CORNERS:
        stiff[f"I_s{c}"] = _r(p.steering.velocity_gain_nm_s_per_rad / p.steering.steer_inertia_kg_m2)
    return stiff


def build_model3d(params: Rover3DParams, terrain: Terrain25D, native: bool = True,
                  analytic_jacobian: bool = False) -> SpatialModel:
    """Assemble the graph, assign causality (SCAP) and generate the equations (Python, and C if ``native``).
    On a terrain with vertical faces each wheel has two contact slots on the terrain's section
    (:mod:`.section25d`); on smooth terrain one, the lowest rim point under the normal.
    ``analytic_jacobian``: the C also holds the Jacobian from the equations' derivatives (``rbs_jac_a``,
    the terrain queries by forward differences of the query alone), which the integrators then take
    instead of finite differences of the right-hand side. Off by default: its source is 4 MB on terrain
    with faces (minutes of compiling) and it did not pay in the measured runs (docs/spatial.md). The C always
    holds the stage matrix's sparse LU (``native.sparse_lu_c``: no fill in the rover's elimination order)."""
    faces = has_edges(terrain)
    slots = FACE_SLOTS if faces else SMOOTH_SLOTS
    if faces:
        check_section(terrain, SECTION_WINDOW_RADII * params.planar.wheel_radius_m)
    key = (pickle.dumps(params), slots, analytic_jacobian)
    if key not in _STRUCTURE3D:
        _STRUCTURE3D[key] = _structure3d(params, slots, terrain, analytic_jacobian)
    shared, source = _STRUCTURE3D[key]
    externals = {"terrain_sec": section_contact_function(terrain)} if faces else \
        {"terrain_hn": terrain_hn_function(terrain)}
    compiled = shared.bind(shared.parameters, externals)
    lib = build_native(source, terrain.pack()) if native else None
    return SpatialModel(params=params, terrain=terrain, compiled=compiled, native=lib)


_STRUCTURE3D: dict[tuple[bytes, tuple[str, ...], bool], tuple[CompiledModel, str]] = {}
"""The generated equations and C source per parameter set and contact slots, once per process (the
terrain reaches them as an external function and, in C, as a data array)."""


def _structure3d(params: Rover3DParams, slots: tuple[str, ...], terrain: Terrain25D,
                 analytic_jacobian: bool = False) -> tuple[CompiledModel, str]:
    faces = len(slots) > 1
    g = build_graph3d(params, slots)
    probes: dict[str, str] = {}
    for w in WHEELS3D:
        main = w + slots[0]
        probes[f"N_{w}"] = _n_total(w, slots)
        probes[f"Fl_{w}"] = " + ".join(f"-e_trl{w}{q}" for q in slots)
        probes[f"Ft_{w}"] = " + ".join(f"-e_trt{w}{q}" for q in slots)
        probes[f"slip_l_{w}"] = f"f_trl{main}"
        probes[f"slip_t_{w}"] = f"f_trt{main}"
        probes[f"pen_{w}"] = f"pen_{main}" if not faces else f"fmax(pen_{w}, pen_{w}2)"
        for ax in AXES:
            probes[f"cp{ax}_{w}"] = f"cp_{main}_{ax}"
            probes[f"c{ax}_{w}"] = f"c_{w}_{ax}"
        # Contact angles in the wheel's plane (n = (-sin alpha, cos alpha) along the heading), as the planar
        # model's: of the main contact, and of the resultant normal force.
        head = f"(aw_{w}_y * {{x}} - aw_{w}_x * {{y}})"
        hl = f"sqrt(aw_{w}_x * aw_{w}_x + aw_{w}_y * aw_{w}_y)"
        probes[f"alpha_{w}"] = f"atan2(-{head.format(x=f'nx_{main}', y=f'ny_{main}')}, nz_{main} * {hl})"
        rx = " + ".join(f"N_{w}{q} * nx_{w}{q}" for q in slots)
        ry = " + ".join(f"N_{w}{q} * ny_{w}{q}" for q in slots)
        rz = " + ".join(f"N_{w}{q} * nz_{w}{q}" for q in slots)
        probes[f"alphaN_{w}"] = f"atan2(-{head.format(x=f'({rx})', y=f'({ry})')}, ({rz}) * {hl} + 1e-12)"
    externals = {"terrain_sec": section_contact_function(terrain)} if faces else \
        {"terrain_hn": terrain_hn_function(terrain)}
    spec = ModelSpec(inputs=INPUTS3D, signals=_signals(params, slots), probes=probes,
                     stiff_rates=stiff_rates3d(params, slots), externals=externals)
    compiled = generate(g, spec)
    source = c_source(compiled.equations, compiled.states, compiled.inputs, compiled.parameters,
                      section_contact_c() if faces else terrain_hn_c(),
                      analytic_jacobian=analytic_jacobian, sparse_lu=True)
    return compiled, source
