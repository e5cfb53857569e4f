"""The master's safety cores against the standards, computed by hand: heartbeat producer frame
and schedule (CiA 301 §7.2.8.3.2.1), 0x1016 entry layout, the bring-up SDO downloads
(CiA 301 §7.2.4.3.3), the e-stop latch, enable controlwords (CiA 402-2), EMCY texts, frame
lengths, and the wheel speed clamp / skid-steer overflow."""

from __future__ import annotations

import math

import pytest

from rover_driver.canopen import cia402
from rover_driver.canopen import codec as cc
from rover_driver.canopen.emcy import emcy_text
from rover_driver.canopen.safety import (
    EstopLatch,
    MasterHeartbeat,
    consumer_heartbeat_entry,
    safety_sdo_writes,
)
from rover_driver.control.skid_steer import clamp_wheel_speeds, wheel_speeds


def test_heartbeat_frame_and_grid_schedule():
    hb = MasterHeartbeat(127, 0.05, 0.25)
    assert (hb.cob_id, hb.payload()) == (0x77F, b"\x05")
    # ticks every 0.01 s for 1 s: frames at 0, 0.05, ..., 0.95 -> 20
    sent = [k for k in range(100) if hb.due(k * 0.01 + 1e-9)]
    assert len(sent) == 20 and hb.sent == 20
    # a late tick (0.08 s gap) sends at once; the next frame stays on the grid
    hb = MasterHeartbeat(1, 0.05, 0.25)
    assert hb.due(0.0) and not hb.due(0.04) and hb.due(0.13) and not hb.due(0.149)
    assert hb.due(0.15)


@pytest.mark.parametrize(
    ("period", "consumer"), [(0.05, 0.1), (0.05, 0.05), (0.05, 66.0), (0.0, 1.0), (0.05, math.nan)]
)
def test_consumer_time_must_exceed_two_periods(period, consumer):
    with pytest.raises(ValueError, match="master_"):
        MasterHeartbeat(127, period, consumer)


def test_consumer_entry_layout():
    # CiA 301 0x1016: bits 23..16 node id, bits 15..0 time [ms]
    assert consumer_heartbeat_entry(127, 0.25) == 0x007F00FA
    assert consumer_heartbeat_entry(1, 65.535) == 0x0001FFFF
    with pytest.raises(ValueError, match="node_id"):
        consumer_heartbeat_entry(128, 0.25)


def test_bring_up_sdo_frames_by_hand():
    writes = safety_sdo_writes(127, 0.25, 15107)
    frames = [cc.sdo_expedited_download(w.index, w.subindex, w.value, w.size) for w in writes]
    assert frames == [
        bytes.fromhex("23161001FA007F00"),  # 0x1016 sub 1 = 0x007F00FA
        bytes.fromhex("2B07600003000000"),  # 0x6007 = 3 quick stop
        bytes.fromhex("2B5A600006000000"),  # 0x605A = 6 quick stop ramp, stay in QSA
        bytes.fromhex("23856000033B0000"),  # 0x6085 = 15107 = 0x3B03
    ]
    assert [w.data() for w in writes] == [
        f[4 : 4 + w.size] for f, w in zip(frames, writes, strict=True)
    ]
    # no master heartbeat: no consumer entry and no abort connection option
    assert [w.index for w in safety_sdo_writes(None, 0.25, 100)] == [0x605A, 0x6085]
    with pytest.raises(ValueError, match="quick stop deceleration"):
        safety_sdo_writes(127, 0.25, 0)


def test_estop_latch():
    latch = EstopLatch()
    assert latch.release() == (True, "no e-stop latched")
    assert latch.on_estop(True) and latch.latched
    assert not latch.on_estop(True)  # repeated true: one latch
    ok, message = latch.release()
    assert not ok and "/estop" in message and latch.latched
    assert not latch.on_estop(False) and latch.latched  # false alone does not release
    assert latch.release()[0] and not latch.latched
    assert latch.latch_count == 1


def test_enable_controlword_never_resets_a_fault():
    S = cia402.State
    assert cia402.enable_controlword(S.SWITCH_ON_DISABLED) == 0x0006  # transition 2
    assert cia402.enable_controlword(S.READY_TO_SWITCH_ON) == 0x0007  # 3
    assert cia402.enable_controlword(S.SWITCHED_ON) == 0x000F  # 4
    assert cia402.enable_controlword(S.QUICK_STOP_ACTIVE) == 0x000F  # 16
    for state in S:
        assert not cia402.enable_controlword(state) & 0x0080
    # device side: quick stop from OPERATION ENABLED is transition 11, enable from QSA is 16
    qsa = cia402.transition(S.OPERATION_ENABLED, cia402.CW_QUICK_STOP)
    assert qsa is S.QUICK_STOP_ACTIVE
    assert cia402.transition(qsa, cia402.CW_QUICK_STOP) is S.QUICK_STOP_ACTIVE
    assert cia402.transition(qsa, 0x000F) is S.OPERATION_ENABLED


def test_emcy_text():
    assert emcy_text(0x2310).startswith("0x2310 over-current")
    assert emcy_text(0x8130) == "0x8130 life guard error or heartbeat error"
    assert emcy_text(0x4299) == "0x4299 device temperature error"  # class of the high byte


@pytest.mark.parametrize(
    ("can_id", "good", "bad"),
    [(0x000, 2, 1), (0x080, 0, 2), (0x083, 8, 7), (0x583, 8, 4), (0x703, 1, 0), (0x703, 1, 2)],
)
def test_malformed_lengths(can_id, good, bad):
    assert cc.malformed_reason(can_id, bytes(good)) is None
    assert cc.malformed_reason(can_id, bytes(bad)) is not None
    assert cc.malformed_reason(0x183, bytes(3)) is None  # PDOs: judged by their mapping


def test_clamp_and_skid_steer_overflow():
    assert clamp_wheel_speeds([10.0, -10.0, 1.0, 7.02], 7.02) == ([7.02, -7.02, 1.0, 7.02], True)
    assert clamp_wheel_speeds([1.0] * 4, 7.02) == ([1.0] * 4, False)
    # (1e308 + 1e308 x 0.23) / 0.08 overflows to inf
    with pytest.raises(ValueError, match="overflow"):
        wheel_speeds(1e308, -1e308, 0.46, 0.08)
    with pytest.raises(ValueError, match="finite"):
        wheel_speeds(math.nan, 0.0, 0.46, 0.08)


def test_stall_gate_defers_once_after_a_gap_longer_than_its_limit():
    from rover_driver.canopen.stall import StallGate

    now = [0.0]
    gate = StallGate(0.125, clock=lambda: now[0])
    verdicts = []
    for t in (0.0, 0.01, 0.02, 0.2, 0.21, 0.4, 0.6, 0.8, 0.81):
        now[0] = t
        verdicts.append(gate.defer())
    # gaps: -, 10, 10, 180 (defer), 10, 190 (defer), 200 (judged: deferred just before), 200
    # (defer), 10
    assert verdicts == [False, False, False, True, False, True, False, True, False]
    gate.reset()  # not supervised meanwhile: the gap since then is no stall
    now[0] = 5.0
    assert gate.defer() is False
