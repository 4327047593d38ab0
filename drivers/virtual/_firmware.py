"""What the virtual bus emulates of each X-series model beyond its control table.

Addresses and sizes come from the SDK's control tables (:mod:`drivers.dynamixel._control_table`);
everything else about a model comes from the registry ``models/servos.toml`` through
:mod:`models.hardware`, the one place a model is described: the physical figures (stall
torque and current, no-load speed, nominal voltage), the Present Current unit, and its
firmware (version, accepted Operating Modes and value ranges, initial values that differ
from the family's). This module holds what is the X-series firmware's as a family: the
common *initial values* of the control table (ROBOTIS e-Manual, "Control Table"), and the
blocks of Indirect Address → Indirect Data entries with the table's true end (the SDK's
tables name only the first entry of each block). Values are raw control-table units.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from types import MappingProxyType

from inbetween.drivers.dynamixel import ControlTable, load_control_table
from inbetween.drivers.errors import DriverError
from inbetween.models.hardware import EmulatedFirmware, ServoModel, load_servo_models

__all__ = ["FirmwareSpec", "IndirectBlock", "spec_for", "supported_models"]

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
class IndirectBlock:
    """Indirect Address ``first``… (2 bytes each, from ``address``) → Indirect Data ``first``…
    (1 byte each, from ``data_address``), ``count`` entries (e-Manual "Indirect Address,
    Indirect Data": X430/X540 have 1–28 at 168–222 → 224–251 and 29–56 at 578–632 → 634–661).

    Attributes:
        first: the number of the block's first entry (1, 29).
        address: the address of its first Indirect Address item.
        data_address: the address of its first Indirect Data byte.
        count: the entries in the block.
    """

    first: int
    address: int
    data_address: int
    count: int


def _indirect_blocks(table: ControlTable) -> tuple[IndirectBlock, ...]:
    # The SDK's table names Indirect Address 1 and Indirect Data 1, whose gap is the first
    # block's size (2 bytes of address per byte of data), and an "Indirect Address Read" /
    # "Indirect Data Read" pair. Past the first block's data that pair opens the second block
    # (X430/X540: 578 → 634, entries 29–56); inside it, it is only the easy SDK's split of the
    # first block into a write part and a read part (XL330: entry 7 at 180 → 230).
    if not (table.has("Indirect Address 1") and table.has("Indirect Data 1")):
        return ()
    a1, d1 = table.item("Indirect Address 1").address, table.item("Indirect Data 1").address
    blocks = [IndirectBlock(1, a1, d1, (d1 - a1) // 2)]
    if table.has("Indirect Address Read") and table.has("Indirect Data Read"):
        a, d = table.item("Indirect Address Read").address, table.item("Indirect Data Read").address
        if a >= d1 + blocks[0].count:
            blocks.append(IndirectBlock(blocks[0].count + 1, a, d, (d - a) // 2))
    return tuple(blocks)


@dataclass(frozen=True)
class FirmwareSpec:
    """What the emulator needs to know about one model beyond its control table.

    ``defaults``: initial control-table values by item name (raw units); ``current_unit_a``
    amperes per Present Current unit (None: the model reports Present Load in 0.1 %
    instead); ``modes`` the Operating Mode values it accepts; ``velocity_limit_max`` the
    largest Velocity Limit it accepts; ``datasheet`` the model's figures from
    ``models/servos.toml``, also offered as ``no_load_rpm``, ``stall_torque_nm``,
    ``stall_current_a`` and ``nominal_voltage_v``; ``indirect`` the Indirect Address → Data
    blocks and ``table_end`` one past the table's last byte (past the SDK table's extent,
    which ends at the first byte of the last block's data).

    Attributes:
        model: the model name (``"xm430_w350"``).
        firmware: the Firmware Version it reports.
        current_unit_a: amperes per Present Current unit (None: Present Load, 0.1 %).
        modes: the Operating Mode values it accepts.
        velocity_limit_max: the largest Velocity Limit it accepts, raw (0.229 rev/min).
        voltage_range: ``(min, max)`` accepted for the voltage limits, raw (0.1 V).
        datasheet: the model's figures at its nominal voltage.
        defaults: initial control-table values by item name, raw units.
        indirect: the Indirect Address → Indirect Data blocks, in address order.
        table_end: one past the highest address of the control table, bytes.
    """

    model: str
    firmware: int
    current_unit_a: float | None
    modes: frozenset[int]
    velocity_limit_max: int
    voltage_range: tuple[int, int]
    datasheet: ServoModel
    defaults: Mapping[str, int] = field(default_factory=dict)
    indirect: tuple[IndirectBlock, ...] = ()
    table_end: int = 0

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


def _spec(model: str, datasheet: ServoModel, fw: EmulatedFirmware) -> FirmwareSpec:
    table = load_control_table(model)
    defaults = {k: v for k, v in _COMMON.items() if table.has(k)}
    defaults["Model Number"] = int(table.model_number or 0)
    defaults["Firmware Version"] = fw.version
    defaults.update(fw.defaults)
    unknown = [k for k in defaults if not table.has(k)]
    if unknown:
        raise DriverError(f"models/servos.toml: {model}: firmware defaults for items its "
                          f"control table lacks: {unknown}")
    indirect = _indirect_blocks(table)
    end = max([table.size_bytes] + [b.data_address + b.count for b in indirect])
    return FirmwareSpec(model, fw.version, datasheet.current_unit_a, frozenset(fw.modes),
                        fw.velocity_limit_max, fw.voltage_range, datasheet,
                        MappingProxyType(defaults), indirect, end)


@cache
def _specs() -> dict[str, FirmwareSpec]:
    """Every model of the registry (``models/servos.toml``) with a ``firmware`` entry."""
    return {m: _spec(m, sheet, sheet.firmware)
            for m, sheet in load_servo_models().items() if sheet.firmware is not None}


def supported_models() -> tuple[str, ...]:
    """Model names the emulator has defaults for.

    Returns:
        The names, sorted (``"xm430_w350"`` …).
    """
    return tuple(sorted(_specs()))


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
