"""drivers.dynamixel._sync_read: Hardware Error Status bits in words (e-Manual bit table), the SDK's
words for results and ERR bytes, and what a Feedback says about which servo failed. The
reads themselves run through DynamixelArm on the virtual bus in test_dynamixel.py."""

from __future__ import annotations

import dynamixel_sdk
import numpy as np
import pytest

from inbetween.drivers.dynamixel import Feedback, describe_hardware_error
from inbetween.drivers.dynamixel._replies import result_text
from inbetween.drivers.virtual._servo import (
    HW_ELECTRICAL_SHOCK,
    HW_ENCODER,
    HW_INPUT_VOLTAGE,
    HW_OVERHEATING,
    HW_OVERLOAD,
)


@pytest.mark.parametrize(
    "bits, words",
    [
        (0, "none"),
        (HW_INPUT_VOLTAGE, "input voltage"),
        (0x24, "overheating, overload"),  # the e-Manual's bit 2 and bit 5
        (HW_ENCODER | HW_ELECTRICAL_SHOCK, "motor encoder, electrical shock"),
        (HW_OVERHEATING | HW_OVERLOAD | HW_INPUT_VOLTAGE, "input voltage, overheating, overload"),
        (0x02, "unknown bits 0x02"),  # bit 1 is unused
    ],
)
def test_hardware_error_bits_in_words(bits, words):
    assert describe_hardware_error(bits) == words


def test_result_text_uses_the_sdks_words():
    ph = dynamixel_sdk.PacketHandler(2.0)
    assert result_text(ph, dynamixel_sdk.COMM_SUCCESS, 0) == "ok"
    assert result_text(ph, dynamixel_sdk.COMM_RX_TIMEOUT, 0) == ph.getTxRxResult(
        dynamixel_sdk.COMM_RX_TIMEOUT)
    assert "hardware alert" in result_text(ph, dynamixel_sdk.COMM_SUCCESS, 0x80)
    assert result_text(ph, dynamixel_sdk.COMM_SUCCESS, 2) == ph.getRxPacketError(2)


def _feedback(error, failed_id=None, result=dynamixel_sdk.COMM_SUCCESS):
    n = len(error)
    return Feedback(ok=False, position_rad=np.zeros(n), velocity_rad_s=np.zeros(n),
                    effort_raw=np.zeros(n), error=np.array(error), failed_id=failed_id,
                    result=result, time_s=0.0, ids=(1, 2, 3)[:n])


def test_feedback_names_the_servo_and_what_went_wrong():
    names = ("base", "shoulder", "elbow")
    assert _feedback([0, 0, 0]).message(names) == "ok"
    alert = _feedback([0, 0x80, 0x80 | 1])
    assert alert.alert_ids == (2, 3)
    assert alert.message(names) == ("servo ID 2 (joint shoulder) reports a hardware error, "
                                    "servo ID 3 (joint elbow) reports a hardware error")
    assert _feedback([0, 0, 7]).message() == "servo ID 3 status error 7"
    silent = _feedback([0, -1, -1], failed_id=2, result=dynamixel_sdk.COMM_RX_TIMEOUT)
    assert silent.alert_ids == () and silent.message(names) == "servo ID 2 (joint shoulder) did not answer"
    corrupt = _feedback([0, 0, -1], failed_id=3, result=dynamixel_sdk.COMM_RX_CORRUPT)
    assert corrupt.message() == "servo ID 3 sent a corrupt reply"
    lost = _feedback([-1, -1, -1], result=dynamixel_sdk.COMM_RX_CORRUPT)
    assert lost.message() == f"sync read of servos [1, 2, 3] failed (result {dynamixel_sdk.COMM_RX_CORRUPT})"
