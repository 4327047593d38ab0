"""What the virtual bus emulates of each X-series model beyond its control table.

Addresses and sizes come from the SDK's control tables (:mod:`drivers.dynamixel._control_table`);
the physical figures (stall torque and current, no-load speed, nominal voltage) come from
the models' datasheet table ``models/servos.toml`` through :mod:`models.hardware`, their
one source. This module holds only what is the firmware's: the *initial values* of the
control table (ROBOTIS e-Manual, "Control Table" of each model), the firmware version,
the Present Current unit, the accepted Operating Modes and value ranges. Values are raw
control-table units.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from types import MappingProxyType

from inbetween.drivers.dynamixel import load_control_table
from inbetween.drivers.errors import DriverError
from inbetween.models.hardware import ServoModel, load_servo_models

__all__ = ["FirmwareSpec", "spec_for", "supported_models"]

# Initial values shared by the X-series (e-Manual control tables); per-model rows override.
_COMMON: dict[str, int] = {
    "ID": 1, "Baud Rate": 1, "Return Delay Time": 250, "Drive Mode": 0, "Operating Mode": 3,
    "Secondary(Shadow) ID": 255, "Protocol Type": 2, "Homing Offset": 0,
    "Moving Threshold": 10, "Temperature Limit": 80, "Max Voltage Limit": 160,
    "Min Voltage Limit": 95, "PWM Limit": 885, "Max Position Limit": 4095,
    "Min Position Limit": 0, "Shutdown": 52, "Torque Enable": 0, "LED": 0,
    "Status Return Level": 2, "Registered Instruction": 0, "Hardware Error Status": 0,
    "Velocity I Gain": 1920, "Velocity P Gain": 100, "Position D Gain": 0,
    "Position I Gain": 0, "Position P Gain": 800, "Feedforward 2nd Gain": 0,
    "Feedforward 1st Gain": 0, "Bus Watchdog": 0, "Profile Acceleration": 0,
    "Profile Velocity": 0, "PWM Slope": 140,
}


@dataclass(frozen=True)
class FirmwareSpec:
    """What the emulator needs to know about one model beyond its control table.

    ``defaults``: initial control-table values by item name (raw units); ``current_unit_a``
    amperes per Present Current unit (None: the model reports Present Load in 0.1 %
    instead); ``modes`` the Operating Mode values it accepts; ``velocity_limit_max`` the
    largest Velocity Limit it accepts; ``datasheet`` the model's figures from
    ``models/servos.toml``, also offered as ``no_load_rpm``, ``stall_torque_nm``,
    ``stall_current_a`` and ``nominal_voltage_v``.

    Attributes:
        model: the model name (``"xm430_w350"``).
        firmware: the Firmware Version it reports.
        current_unit_a: amperes per Present Current unit (None: Present Load, 0.1 %).
        modes: the Operating Mode values it accepts.
        velocity_limit_max: the largest Velocity Limit it accepts, raw (0.229 rev/min).
        voltage_range: ``(min, max)`` accepted for the voltage limits, raw (0.1 V).
        datasheet: the model's figures at its nominal voltage.
        defaults: initial control-table values by item name, raw units.
    """

    model: str
    firmware: int
    current_unit_a: float | None
    modes: frozenset[int]
    velocity_limit_max: int
    voltage_range: tuple[int, int]
    datasheet: ServoModel
    defaults: Mapping[str, int] = field(default_factory=dict)

    @property
    def no_load_rpm(self) -> float:
        return self.datasheet.no_load_speed_rpm

    @property
    def stall_torque_nm(self) -> float:
        return self.datasheet.stall_torque_nm

    @property
    def stall_current_a(self) -> float:
        return self.datasheet.stall_current_a

    @property
    def nominal_voltage_v(self) -> float:
        return self.datasheet.nominal_voltage_v


@dataclass(frozen=True)
class _Firmware:
    firmware: int
    current_unit_a: float | None
    modes: tuple[int, ...]
    vel_max: int
    voltage_range: tuple[int, int]
    overrides: Mapping[str, int]


def _fw(*, firmware: int, current_unit_a: float | None, modes: tuple[int, ...], vel_max: int,
        voltage_range: tuple[int, int], **overrides: int) -> _Firmware:
    return _Firmware(firmware, current_unit_a, modes, vel_max, voltage_range,
                     {k.replace("_", " "): v for k, v in overrides.items()})


def _spec(model: str, fw: _Firmware, datasheet: ServoModel) -> FirmwareSpec:
    table = load_control_table(model)
    defaults = {k: v for k, v in _COMMON.items() if table.has(k)}
    defaults["Model Number"] = int(table.model_number or 0)
    defaults["Firmware Version"] = fw.firmware
    defaults.update(fw.overrides)
    unknown = [k for k in defaults if not table.has(k)]
    if unknown:
        raise DriverError(f"servo_specs {model}: defaults for items it lacks: {unknown}")
    return FirmwareSpec(model, fw.firmware, fw.current_unit_a, frozenset(fw.modes), fw.vel_max,
                     fw.voltage_range, datasheet, MappingProxyType(defaults))


_ALL_MODES = (0, 1, 3, 4, 5, 16)
_NO_CURRENT_MODES = (1, 3, 4, 16)  # XL430/XC430 have no current sensing

# Firmware facts per model (e-Manual control tables). Velocity Limit defaults equal the
# no-load speed of servos.toml in 0.229 rpm units.
_FIRMWARE: dict[str, _Firmware] = {
    "xl430_w250": _fw(firmware=52, current_unit_a=None, modes=_NO_CURRENT_MODES, vel_max=1023,
                      voltage_range=(60, 140), Temperature_Limit=72, Max_Voltage_Limit=140,
                      Min_Voltage_Limit=60, Velocity_Limit=265, Velocity_I_Gain=1000,
                      Position_P_Gain=640, Position_D_Gain=4000),
    "xc430_w150": _fw(firmware=52, current_unit_a=None, modes=_NO_CURRENT_MODES, vel_max=1023,
                      voltage_range=(60, 140), Temperature_Limit=72, Max_Voltage_Limit=140,
                      Min_Voltage_Limit=60, Velocity_Limit=460, Velocity_I_Gain=1000,
                      Position_P_Gain=640, Position_D_Gain=4000),
    "xm430_w350": _fw(firmware=48, current_unit_a=0.00269, modes=_ALL_MODES, vel_max=1023,
                      voltage_range=(95, 160), Current_Limit=1193, Velocity_Limit=200),
    "xm430_w210": _fw(firmware=48, current_unit_a=0.00269, modes=_ALL_MODES, vel_max=1023,
                      voltage_range=(95, 160), Current_Limit=1193, Velocity_Limit=330),
    "xm540_w270": _fw(firmware=48, current_unit_a=0.00269, modes=_ALL_MODES, vel_max=1023,
                      voltage_range=(95, 160), Current_Limit=2047, Velocity_Limit=128),
    "xl330_m288": _fw(firmware=46, current_unit_a=0.001, modes=_ALL_MODES, vel_max=2047,
                      voltage_range=(31, 70), Temperature_Limit=70, Max_Voltage_Limit=70,
                      Min_Voltage_Limit=35, Current_Limit=1750, Velocity_Limit=445,
                      Velocity_I_Gain=1000, Position_P_Gain=400),
}


@cache
def _specs() -> dict[str, FirmwareSpec]:
    sheets = load_servo_models()
    missing = [m for m in _FIRMWARE if m not in sheets]
    if missing:
        raise DriverError(f"models/servos.toml: no datasheet figures for emulated model(s) "
                          f"{', '.join(missing)}")
    return {m: _spec(m, fw, sheets[m]) for m, fw in _FIRMWARE.items()}


def supported_models() -> tuple[str, ...]:
    """Model names the emulator has defaults for.

    Returns:
        The names, sorted (``"xm430_w350"`` …).
    """
    return tuple(sorted(_FIRMWARE))


def spec_for(model: str | int) -> FirmwareSpec:
    """The :class:`FirmwareSpec` of ``model``.

    Args:
        model: a model name in any spelling or a model number.

    Returns:
        Its spec; a DriverError naming the emulated models for another.
    """
    name = load_control_table(model).model_name
    try:
        return _specs()[name]
    except KeyError:
        raise DriverError(
            f"virtual servo: no defaults for model {name!r} "
            f"(emulated: {', '.join(supported_models())})") from None
