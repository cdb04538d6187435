"""The simulated plant as the real-time node drives it: voltages in, measurements out (no ROS).

:class:`SimPlant` owns the rover model and its fixed-step stepper. ``advance_to(t)`` takes
whole physics steps on simulated time; ``snapshot()`` returns what the node publishes.
"""

from __future__ import annotations

from dataclasses import dataclass

from .fixed_step import FixedStepPlant
from .motor import reflected_inertia_kg_m2, wheel_torque_nm
from .params import WHEELS, RoverParams
from .rover_model import build_model
from .simulate import start_state
from .terrain import Terrain

JOINTS = ("rocker", "bogie", "wheel_front", "wheel_middle", "wheel_rear")


@dataclass
class Snapshot:
    """Measurements at one instant (SI units)."""

    t: float
    joint_position: list[float]  # JOINTS order: rho, beta (rad), wheel angles relative to their links (rad)
    joint_velocity: list[float]  # rad/s (wheels: relative to the bogie (front, middle) or rocker (rear))
    joint_effort: list[float]  # N m: bogie stop torque on the bogie joint, wheel torques
    x_G: float
    y_G: float
    pitch: float  # phi (rad), counter-clockwise in the rover's plane
    v_Gx: float
    v_Gy: float
    pitch_rate: float
    normal_force: list[float]  # front, middle, rear
    tangential_force: list[float]
    contact_angle: list[float]
    slip: list[float]
    current: list[float]
    wheel_torque: list[float]
    voltage: list[float]


class SimPlant(FixedStepPlant):
    """Fixed-step bond-graph plant for the node."""

    def __init__(self, params: RoverParams, terrain: Terrain, physics_rate_hz: float, x_rear_m: float = 0.0) -> None:
        self.params = params
        self.terrain = terrain
        self.x_rear_m = x_rear_m
        self.model = build_model(params, terrain)
        super().__init__(self.model, start_state(self.model, x_rear_m), physics_rate_hz)
        self._idx = {s: i for i, s in enumerate(self.model.states)}
        probes = self.model.compiled.probes
        self._p = {name: probes.index(name) for name in probes}
        self._j_eq = reflected_inertia_kg_m2(params)

    def set_voltages(self, volts: list[float]) -> None:
        self.u[:3] = volts

    def snapshot(self) -> Snapshot:
        x = self.stepper.x
        pr = self.stepper.probes(self.u)
        i = self._idx
        p = self.params
        m = p.motor
        rho, psi = x[i["rho"]], x[i["psi"]]
        rho_dot = x[i["p_I_J"]] / p.pitch_inertia_kg_m2
        psi_dot = x[i["p_I_bogie"]] / p.links.bogie_inertia_kg_m2
        omegas = [x[i[f"p_I_w{w}"]] / self._j_eq for w in WHEELS]
        currents = [x[i[f"p_I_L{w}"]] / m.inductance_h for w in WHEELS]
        torques = [wheel_torque_nm(c, m) for c in currents]
        lo, hi = p.limits.bogie_rad
        beta = psi - rho
        over = max(beta - hi, 0.0) + min(beta - lo, 0.0)
        stop_torque = -p.links.bogie_stop_stiffness_nm_per_rad * over
        return Snapshot(
            t=self.stepper.t,
            joint_position=[rho, beta] + [float(x[i[f"theta_{w}"]]) for w in WHEELS],
            joint_velocity=[rho_dot, psi_dot - rho_dot, *omegas],
            joint_effort=[0.0, stop_torque, *torques],
            x_G=float(x[i["x_G"]]), y_G=float(x[i["y_G"]]), pitch=float(rho),
            v_Gx=float(x[i["p_I_mx"]] / p.mass_kg), v_Gy=float(x[i["p_I_my"]] / p.mass_kg), pitch_rate=float(rho_dot),
            normal_force=[float(pr[self._p[f"N_{w}"]]) for w in WHEELS],
            tangential_force=[float(pr[self._p[f"T_{w}"]]) for w in WHEELS],
            contact_angle=[float(pr[self._p[f"alpha_{w}"]]) for w in WHEELS],
            slip=[float(pr[self._p[f"slip_{w}"]]) for w in WHEELS],
            current=currents, wheel_torque=torques, voltage=[float(v) for v in self.u[:3]],
        )
