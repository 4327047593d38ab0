"""drivers.virtual._firmware: firmware facts of the emulated models; datasheet figures from models."""

from __future__ import annotations

import pytest

from inbetween.drivers.dynamixel import BAUD_BPS
from inbetween.drivers.virtual import spec_for, supported_models
from inbetween.drivers.virtual._servo import VEL_UNIT_TICKS_S
from inbetween.models.hardware import load_servo_models


@pytest.mark.parametrize("model", supported_models())
def test_datasheet_figures_come_from_the_models_table(model):
    spec, sheet = spec_for(model), load_servo_models()[model]
    assert spec.datasheet == sheet
    assert (spec.stall_torque_nm, spec.no_load_rpm, spec.nominal_voltage_v) == \
        (sheet.stall_torque_nm, sheet.no_load_speed_rpm, sheet.nominal_voltage_v)
    assert spec.stall_current_a == sheet.stall_current_a > 0
    # The firmware's default Velocity Limit is the datasheet's no-load speed (0.229 rpm units).
    limit_rpm = spec.defaults["Velocity Limit"] * VEL_UNIT_TICKS_S * 60 / 4096
    assert limit_rpm == pytest.approx(sheet.no_load_speed_rpm, rel=0.03)


def test_spellings_and_the_baud_table():
    assert spec_for("XM430-W350") is spec_for("xm430_w350")
    assert spec_for(1020).model == "xm430_w350"          # by model number
    assert BAUD_BPS[3] == 1_000_000 and BAUD_BPS[1] == 57600
