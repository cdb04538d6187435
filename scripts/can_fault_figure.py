"""The README's CAN fault figure: python scripts/can_fault_figure.py  (writes docs/img/can_fault.png).

The VESC backend drives the CAN emulator's rover on a python-can ``virtual`` bus (one process,
one simulated clock, no network): 9.5 V on every wheel; at 1.0 s the middle controller goes
silent, the backend faults and commands duty 0 on every wheel; at 2.0 s the controller speaks
again, and at 2.5 s a reset is requested and driving resumes.
"""

from __future__ import annotations

import sys
import uuid
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this source tree, not an installed copy

import can
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from rocker_bogie_sim.hal.emulator import CanEmulator
from rocker_bogie_sim.hal.vesc import VescBackend
from rocker_bogie_sim.physics.params import load_params

OUT = Path(__file__).resolve().parents[1] / "docs" / "img" / "can_fault.png"
DT_S, TICK_S, END_S = 0.001, 0.01, 3.5
SILENT_S, BACK_S, RESET_S = 1.0, 2.0, 2.5


def main() -> None:
    params = load_params()
    channel = uuid.uuid4().hex
    emu_bus = can.Bus(interface="virtual", channel=channel)
    emu = CanEmulator("vesc", emu_bus, params, [1, 2, 3])
    clock = [0.0]
    backend = VescBackend.from_options(params, {
        "interface": "virtual", "channel": channel, "bitrate": 500000, "ids": [1, 2, 3], "feedback_timeout_s": 0.2,
        "angle_sensor_id": -1, "send_rate_hz": 100.0}, clock=lambda: clock[0])
    volts = [params.motor.nominal_voltage_v] * 3
    rows = []
    backend.configure()
    for k in range(round(END_S / DT_S)):
        t = round((k + 1) * DT_S, 9)
        clock[0] = t
        if abs(t - SILENT_S) < DT_S / 2:
            emu.inject("silent", "middle")
        if abs(t - BACK_S) < DT_S / 2:
            emu.clear()
        if abs(t - 0.05) < DT_S / 2:
            backend.activate()
        emu.step(t)
        if k % round(TICK_S / DT_S) == 0:  # the plant node's 100 Hz tick
            if abs(t - RESET_S) < TICK_S / 2:
                backend.reset_fault()
            if backend.state.value == "active":
                backend.write(volts)
            backend.update(t, 1)
        st = emu.status()
        rows.append([t, *st["wheel_rad_s"], *st["duty"], backend.state.value == "fault"])
    backend.close()
    emu_bus.shutdown()
    a = np.array(rows, dtype=float)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 5.2), sharex=True, constrained_layout=True)
    for k, name in enumerate(("front", "middle", "rear")):
        ax1.plot(a[:, 0], a[:, 1 + k], label=name, lw=1.6, ls=("-", "--", ":")[k])
        ax2.plot(a[:, 0], a[:, 4 + k], label=name, lw=1.6, ls=("-", "--", ":")[k])
    fault = a[:, 7] > 0.5
    for ax in (ax1, ax2):
        ax.fill_between(a[:, 0], 0, 1, where=fault, color="tab:red", alpha=0.12, transform=ax.get_xaxis_transform(),
                        label="backend in fault")
        ax.axvline(SILENT_S, color="grey", lw=0.8)
        ax.axvline(BACK_S, color="grey", lw=0.8)
        ax.axvline(RESET_S, color="grey", lw=0.8)
        ax.grid(alpha=0.3)
    ax1.set_ylabel("wheel speed (rad/s)")
    ax2.set_ylabel("duty the controllers got")
    ax2.set_xlabel("t (s)")
    ax1.text(SILENT_S, ax1.get_ylim()[1] * 0.92, " middle controller silent", fontsize=8)
    ax1.text(BACK_S, ax1.get_ylim()[1] * 0.80, " feedback back", fontsize=8)
    ax1.text(RESET_S, ax1.get_ylim()[1] * 0.68, " reset_fault", fontsize=8)
    ax1.legend(loc="lower right", fontsize=8, ncol=4)
    ax1.set_title("VESC backend and CAN emulator: a silent controller stops every wheel until a reset")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=110)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
