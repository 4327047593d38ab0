"""drivers.dynamixel._control_table: the SDK's shipped .model files, parsed."""

from __future__ import annotations

import dataclasses

import pytest
from dynamixel_easy_sdk.control_table import ControlTable as EasyTable

from inbetween.drivers.dynamixel import (
    BAUD_BPS,
    baud_index,
    known_models,
    load_control_table,
    model_name_for_number,
    model_number_for_name,
)
from inbetween.drivers.errors import DriverError


@pytest.mark.parametrize("spelling", ["xm430_w350", "XM430-W350", "xm430-w350", 1020, "1020"])
def test_every_spelling_gives_the_same_table(spelling):
    t = load_control_table(spelling)
    assert t.model_name == "xm430_w350"
    assert t.model_number == 1020
    assert t is load_control_table("xm430_w350")


def test_items_agree_with_the_sdks_own_parser():
    # Oracle: dynamixel_easy_sdk parses the same files its own way.
    for number in (1020, 1030, 1060, 1070, 1120, 1200):
        ours = load_control_table(number)
        theirs = EasyTable.getControlTable(number)
        for name, item in ours.items.items():
            if name.startswith("Indirect"):  # aliases share addresses; the SDK keeps the last
                continue
            assert (item.address, item.size) == (theirs[name].address, theirs[name].size), name


def test_known_x_series_addresses():
    t = load_control_table("XL430-W250")
    assert (t.item("Torque Enable").address, t.item("Torque Enable").size) == (64, 1)
    assert (t.item("Present Position").address, t.item("Present Position").size) == (132, 4)
    assert t.has("Present Load") and not t.has("Present Current")
    assert load_control_table("XM430-W350").has("Present Current")


def test_type_and_unit_sections():
    t = load_control_table("xm430_w350")
    assert t.zero_radian_ticks == 2048
    assert t.type_info["value_of_max_radian_position"] == 4095
    assert t.velocity_rad_s_per_unit == pytest.approx(0.229 * 2 * 3.141592653589793 / 60, rel=1e-3)
    assert t.unit_info["Present Velocity"].unit == "rad/s"
    assert t.unit_info["Present Velocity"].signed


def test_missing_item_names_the_model():
    with pytest.raises(DriverError, match=r"xl430_w250.*1060.*'Present Current'"):
        load_control_table("xl430_w250").item("Present Current")


def test_unknown_model_and_number():
    with pytest.raises(DriverError, match="no model 'ax_12'"):
        load_control_table("AX-12")
    with pytest.raises(DriverError, match="unknown model number 4242"):
        model_name_for_number(4242)


def test_known_models_and_numbers_round_trip():
    models = known_models()
    assert "xm430_w350" in models and "dynamixel" not in models
    for m in ("xl430_w250", "xm430_w210", "xl330_m288", "xc430_w150", "xm540_w270"):
        assert model_name_for_number(model_number_for_name(m)) == m
    assert model_number_for_name("xl330_m288_fw52") == 1200
    assert all(load_control_table(m).items for m in models)


def test_frozen():
    t = load_control_table(1020)
    with pytest.raises(dataclasses.FrozenInstanceError):
        t.model_number = 1  # type: ignore[misc]
    with pytest.raises(TypeError):
        t.items["Goal Position"] = None  # type: ignore[index]


def test_baud_index_inverts_the_baud_table_and_names_a_rate_it_lacks():
    assert all(baud_index(bps, "here") == k for k, bps in BAUD_BPS.items())
    with pytest.raises(DriverError, match=r"^bus --baud: 12345 baud is not an X-series rate \(\[9600, "):
        baud_index(12345, "bus --baud")
