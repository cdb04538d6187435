"""CAN emulator: the rover's VESC or ODrive motor controllers on a python-can bus, driven by the plant.

Hardware in the loop without hardware. Each emulated controller answers commands and streams
feedback as its firmware does, and the bond-graph plant (``SimPlant``) turns the commands into
wheel motion:

* VESC: SET_DUTY puts ``duty x V_in`` on the motor (V_in the battery, ``can.supply_voltage_v``, or
  the injected low voltage); no command for ``command_timeout_s`` releases the motor (duty 0), as
  the firmware's timeout does. Streams STATUS, STATUS_4 and STATUS_5 at ``feedback_rate_hz``.
  The emulation has no thermal model: temperatures stay at 25 degC.
* ODrive (CAN Simple 0.6): Set_Axis_State, Set_Controller_Mode, Set_Input_Torque, Set_Input_Vel,
  Clear_Errors, Estop. In CLOSED_LOOP_CONTROL the axis makes a motor torque: the torque command
  (torque control), or ``vel_gain (2 pi vel - w_motor) + torque_ff`` (velocity control, P only,
  with the ODrive configured as ``odrive.py`` says: vel_gain = k_t k_e / R per rad/s). That torque
  is turned back into the motor voltage that gives its current through the plant's motor law:
  ``i = torque / k_t``, ``V = R i + k_e w_motor`` (clamped to the bus voltage),
  recomputed every emulator step (1 ms) from the plant's wheel speed; the plant's own electrical
  state then settles on that current within L/R (0.1 ms). Otherwise the motor is open (zero current:
  ``V = k_e w_motor``). Streams Get_Encoder_Estimates, Get_Iq, Get_Bus_Voltage_Current at
  ``feedback_rate_hz`` and the Heartbeat at ``heartbeat_rate_hz`` (the firmware default is 10 Hz).
* The angle sensor frame (``angle_sensor_id`` >= 0) with the plant's rocker and bogie angles.
* Three ids drive the plant's front, middle and rear wheel; with six, ids 4-6 are the rover's other
  side: they answer and stream the same wheel's state, their commands are recorded but the planar
  plant follows the first three.

Fault injection (``inject``), per controller or all: ``silent`` (no frames at all), ``no_heartbeat``
(ODrive: heartbeat stops; VESC: STATUS stops), ``drop`` (each frame lost with probability VALUE,
default 1), ``delay`` (every frame VALUE s late), ``error`` (ODrive axis error VALUE, default
DRV_FAULT; the axis disarms; Clear_Errors does not clear an injected error until ``clear``),
``undervoltage`` (bus voltage VALUE V), ``bus_off`` (one bus-off error frame); ``clear`` ends them all.

Modules: :mod:`.core` (``CanEmulator``: the plant, the bus, fault injection, the scheduling of the
frames), :mod:`.vesc` and :mod:`.odrive` (one controller class each: the commands it accepts, the
motor voltage it applies, the feedback frames it emits; ``CONTROLLERS`` maps the protocol to it),
:mod:`.run` (the real-time loop and its stdin control), ``__main__`` (``python -m``).
"""

from .base import EmulatedController, EmulatorError, PlantWheel
from .core import CONTROLLERS, FAULT_KINDS, PROTOCOLS, CanEmulator
from .odrive import OdriveController
from .vesc import VescController

__all__ = ["CONTROLLERS", "FAULT_KINDS", "PROTOCOLS", "CanEmulator", "EmulatedController", "EmulatorError",
           "OdriveController", "PlantWheel", "VescController"]
