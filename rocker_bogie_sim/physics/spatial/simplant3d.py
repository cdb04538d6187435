"""The spatial plant as the real-time node drives it: six voltages and four steering angles in,
measurements out (no ROS), with the fixed-step stepper of the planar node (:class:`~..simulate.Stepper`).

Joints (:data:`JOINTS3D`, the names of ``joint_states`` and of the spatial URDF), angles in rad:

* ``rocker_left``, ``rocker_right``: each rocker's angle relative to the body, +delta and -delta
  (the differential), counter-clockwise seen from the rover's right side (about -Y), as in the
  planar model;
* ``bogie_left``, ``bogie_right``: each bogie's angle relative to its rocker (the planar beta);
* ``steer_front_left`` ... ``steer_rear_right``: the corner steering angles, counter-clockwise seen
  from above (about the link's Z);
* ``wheel_front_left`` ... ``wheel_rear_right``: each wheel's spin relative to its link (positive
  rolls forward, the planar convention).

Wheels are named :func:`~.steering.wheel_name` (``front_left`` ...) in the order of
:data:`~.kinematics3d.WHEELS3D`; the four steered ones in the order of
:data:`~.params3d.CORNERS`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fixed_step import FixedStepPlant
from ..motor import reflected_inertia_kg_m2, wheel_torque_nm
from .kinematics3d import WHEELS3D, Joints3D
from .params3d import CORNERS, SIDE_SIGN, SIDES, Rover3DParams
from .plant3d import build_model3d
from .run3d import start_state3d
from .steering import wheel_name
from .terrain25d import Terrain25D

SIDE_WORDS = {"L": "left", "R": "right"}
WHEEL_NAMES3D = tuple(wheel_name(w) for w in WHEELS3D)
"""front_left, front_right, middle_left, middle_right, rear_left, rear_right."""
STEERED_NAMES = tuple(wheel_name(c) for c in CORNERS)
"""front_left, front_right, rear_left, rear_right."""
JOINTS3D = (*(f"rocker_{SIDE_WORDS[s]}" for s in SIDES), *(f"bogie_{SIDE_WORDS[s]}" for s in SIDES),
            *(f"steer_{n}" for n in STEERED_NAMES), *(f"wheel_{n}" for n in WHEEL_NAMES3D))


def joints_from_named(position_rad: dict[str, float]) -> Joints3D:
    """The :class:`~.kinematics3d.Joints3D` of joint_states' named angles (:data:`JOINTS3D`; a missing
    steering angle is 0; the differential is ``rocker_left``)."""
    return Joints3D(delta=float(position_rad["rocker_left"]), beta_L=float(position_rad["bogie_left"]),
                    beta_R=float(position_rad["bogie_right"]),
                    steer={c: float(position_rad.get(f"steer_{wheel_name(c)}", 0.0)) for c in CORNERS})


@dataclass
class Snapshot3D:
    """Measurements at one instant (SI units, world frame REP 103 unless said)."""

    t: float
    joint_position: list[float]  # JOINTS3D order
    joint_velocity: list[float]
    joint_effort: list[float]  # N m: the wheel torques (0 on the other joints)
    position_m: tuple[float, float, float]  # body CoM G
    quaternion_xyzw: tuple[float, float, float, float]  # body orientation (normalised)
    velocity_m_s: tuple[float, float, float]  # of G, world frame
    angular_velocity_rad_s: tuple[float, float, float]  # body frame
    normal_force: list[float]  # WHEEL_NAMES3D order
    traction_force: list[float]  # along the rolling direction in the tangent plane
    lateral_force: list[float]  # along n x l
    slip: list[float]  # along the rolling direction (m/s)
    contact_point: list[tuple[float, float, float]]
    wheel_centre: list[tuple[float, float, float]]
    current: list[float]
    wheel_torque: list[float]
    voltage: list[float]
    steer_command: list[float]  # CORNERS order (rad)

    def rotation(self) -> np.ndarray:
        """The body's rotation matrix (body to world)."""
        x, y, z, w = self.quaternion_xyzw
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


class Measurements3D:
    """The measurements (:class:`Snapshot3D`) of a spatial model's state vector and probes, for the node's
    plant and for offline runs (``bag/offline3d.py``) alike."""

    def __init__(self, params: Rover3DParams, states: list[str], probes: list[str]) -> None:
        self.params = params
        self._i = {s: k for k, s in enumerate(states)}
        self._p = {name: k for k, name in enumerate(probes)}
        pl, lk, st, body = params.planar, params.links, params.steering, params.body
        self._j_eq = reflected_inertia_kg_m2(pl)
        self._i_diff = lk.differential_inertia_kg_m2 + 2.0 * lk.rocker_inertia_kg_m2
        self._inertia = (body.roll_inertia_kg_m2, body.pitch_inertia_kg_m2 + 2.0 * lk.rocker_inertia_kg_m2,
                         body.yaw_inertia_kg_m2)
        self._i_bogie = pl.links.bogie_inertia_kg_m2
        self._i_steer = st.steer_inertia_kg_m2

    def joints(self, x: np.ndarray) -> tuple[list[float], list[float]]:
        """(positions, velocities) of the JOINTS3D from the state alone (no contact probes: cheap)."""
        i = self._i
        w_pitch = float(x[i["p_I_Jy"]]) / self._inertia[1]
        delta_rate = float(x[i["p_I_diff"]]) / self._i_diff
        delta = float(x[i["delta"]])
        theta_y = float(x[i["theta_y"]])
        pos: list[float] = [SIDE_SIGN[s] * delta for s in SIDES]
        vel: list[float] = [SIDE_SIGN[s] * delta_rate for s in SIDES]
        for s in SIDES:  # beta = psi + theta_y - sign delta
            sg = SIDE_SIGN[s]
            pos.append(float(x[i[f"psi_{s}"]]) + theta_y - sg * delta)
            vel.append(float(x[i[f"p_I_bogie{s}"]]) / self._i_bogie + w_pitch - sg * delta_rate)
        for c in CORNERS:
            pos.append(float(x[i[f"sigma_{c}"]]))
            vel.append(float(x[i[f"p_I_s{c}"]]) / self._i_steer)
        for w in WHEELS3D:
            pos.append(float(x[i[f"theta_{w}"]]))
            vel.append(float(x[i[f"p_I_w{w}"]]) / self._j_eq)
        return pos, vel

    def __call__(self, t: float, x: np.ndarray, pr: np.ndarray, u: np.ndarray) -> Snapshot3D:
        """At time ``t`` (s): state ``x``, probes ``pr``, inputs ``u`` (six voltages, four steering commands)."""
        i, p = self._i, self._p
        m = self.params.planar.motor
        mass = self.params.body.mass_kg
        w_body = tuple(float(x[i[f"p_I_J{a}"]]) / self._inertia[k] for k, a in enumerate("xyz"))
        pos, vel = self.joints(x)
        currents = [float(x[i[f"p_I_L{w}"]]) / m.inductance_h for w in WHEELS3D]
        torques = [wheel_torque_nm(a, m) for a in currents]
        q = np.array([x[i[f"q{k}"]] for k in range(4)], dtype=float)
        q /= float(np.linalg.norm(q))
        return Snapshot3D(
            t=t, joint_position=pos, joint_velocity=vel,
            joint_effort=[0.0] * (len(JOINTS3D) - len(WHEELS3D)) + torques,
            position_m=(float(x[i["x_G"]]), float(x[i["y_G"]]), float(x[i["z_G"]])),
            quaternion_xyzw=(float(q[1]), float(q[2]), float(q[3]), float(q[0])),
            velocity_m_s=tuple(float(x[i[f"p_I_m{a}"]]) / mass for a in "xyz"),  # type: ignore[arg-type]
            angular_velocity_rad_s=w_body,  # type: ignore[arg-type]
            normal_force=[float(pr[p[f"N_{w}"]]) for w in WHEELS3D],
            traction_force=[float(pr[p[f"Fl_{w}"]]) for w in WHEELS3D],
            lateral_force=[float(pr[p[f"Ft_{w}"]]) for w in WHEELS3D],
            slip=[-float(pr[p[f"slip_l_{w}"]]) for w in WHEELS3D],  # r omega - v: the planar sign
            contact_point=[tuple(float(pr[p[f"cp{a}_{w}"]]) for a in "xyz") for w in WHEELS3D],  # type: ignore[misc]
            wheel_centre=[tuple(float(pr[p[f"c{a}_{w}"]]) for a in "xyz") for w in WHEELS3D],  # type: ignore[misc]
            current=currents, wheel_torque=torques, voltage=[float(v) for v in u[:6]],
            steer_command=[float(v) for v in u[6:10]])


class SpatialSimPlant(FixedStepPlant):
    """Fixed-step spatial bond-graph plant for the node (inputs held between steps)."""

    def __init__(self, params: Rover3DParams, terrain: Terrain25D, physics_rate_hz: float,
                 x_rear_m: float = 0.0) -> None:
        self.params = params
        self.terrain = terrain
        self.x_rear_m = x_rear_m
        self.model = build_model3d(params, terrain)
        super().__init__(self.model, start_state3d(self.model, x_rear_m), physics_rate_hz)  # type: ignore[arg-type]
        self.measure = Measurements3D(params, self.model.compiled.states, self.model.compiled.probes)

    def set_voltages(self, volts: list[float]) -> None:
        """Six armature voltages (V), WHEELS3D order."""
        self.u[:6] = volts

    def set_steering(self, angles_rad: list[float]) -> None:
        """Four steering commands (rad), CORNERS order."""
        self.u[6:10] = angles_rad

    def joint_state(self) -> tuple[list[float], list[float]]:
        """(positions, velocities) of the JOINTS3D, from the state alone (no contact probes: cheap)."""
        return self.measure.joints(self.stepper.x)

    def snapshot(self) -> Snapshot3D:
        return self.measure(self.stepper.t, self.stepper.x, self.stepper.probes(self.u), self.u)
