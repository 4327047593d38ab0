"""drivers.dynamixel._scan: a ping sweep finds the hardware map's servos and reports missing,
unexpected and wrong-model servos (on the virtual bus through DynamixelArm.scan)."""

from __future__ import annotations

from stream_rig import BAUD_1M, make_rig

from inbetween.drivers.virtual import VirtualServo


def test_scan_finds_the_map():
    rig = make_rig(prepare=False)
    result = rig.arm.scan()
    assert result.ok and result.problems() == []
    assert [s.id for s in result.found] == [1, 2, 3, 4, 5, 6]
    assert {s.model_name for s in result.found} == {"xm430_w350", "xl430_w250"}
    assert all(s.firmware is not None for s in result.found)



def test_scan_reports_missing_unexpected_and_wrong_model():
    servos = [VirtualServo("xm430_w350", 1, baud_index=BAUD_1M),
              VirtualServo("xm430_w350", 2, baud_index=BAUD_1M),
              # 3 missing; 4 is an XM430 where the map has an XL430; 9 is not in the map
              VirtualServo("xm430_w350", 4, baud_index=BAUD_1M),
              VirtualServo("xl430_w250", 5, baud_index=BAUD_1M),
              VirtualServo("xl430_w250", 6, baud_index=BAUD_1M),
              VirtualServo("xl430_w250", 9, baud_index=BAUD_1M)]
    rig = make_rig(servos=servos, prepare=False)
    result = rig.arm.scan(ids=range(1, 12))
    assert not result.ok
    assert result.missing == (3,)
    assert result.unexpected == (9,)
    assert result.wrong_model == ((4, "xl430_w250", "xm430_w350"),)
    text = " | ".join(result.problems())
    assert "servo ID 3 did not answer" in text and "servo ID 9" in text and "ID 4 is a" in text
    assert result.to_dict()["ok"] is False


def test_replies_of_other_requests_never_make_a_servo_another_model():
    """Pings and firmware reads with a fifth of the replies late, duplicated or foreign:
    every model number and firmware version found is the servo's own."""
    from inbetween.drivers.virtual import Fault

    faults = [Fault("late", probability=0.07), Fault("duplicate", probability=0.07),
              Fault("foreign", probability=0.07)]
    for seed in range(4):
        rig = make_rig(prepare=False, seed=seed, faults=faults)
        result = rig.arm.scan()
        assert result.ok, result.problems()
        for s in result.found:
            servo = rig.bus.servo(s.id)
            assert s.model_number == servo.get("Model Number")
            assert s.firmware == servo.get("Firmware Version")
    assert rig.arm.ph.mismatches > 0


def test_a_servo_whose_answers_disagree_is_reported_not_guessed():
    from inbetween.drivers.dynamixel._scan import _agreed

    answers = iter([1020, 1060, 1020, 1060, 1020, 1060])
    assert _agreed(lambda _k: next(answers), 3, 6) == (None, (1020, 1060, 1020, 1060, 1020, 1060))
    answers = iter([None, 1060, None, 1060])
    assert _agreed(lambda _k: next(answers), 3, 6) == (1060, (1060,))
    assert _agreed(lambda _k: None, 3, 6) is None
