"""Codec, 402 state machine and pure-core tests against vectors computed by hand from the standards.

Sources of the vectors are given next to each one: CiA 301 v4.2.0 (NMT, heartbeat, SYNC, EMCY,
SDO, PDO), CiA 402-2 (statusword/controlword coding, per-mille scaling), CiA 401 (0x6401),
linux/can/error.h (SocketCAN error frames), maxon "Technology - short and to the point" (M = k_M·I).
"""

from __future__ import annotations

import contextlib
import math
import time

import can
import canopen
import pytest

from rover_driver.canopen import cia402
from rover_driver.canopen import codec as cc
from rover_driver.canopen.cia402 import State
from rover_driver.canopen.constants import DriveConstants
from rover_driver.canopen.drive import Cia402Master, decode_pdo
from rover_driver.control.pid import PidGains, VelocityPid
from rover_driver.control.potentiometer import PotCalibration
from rover_driver.control.skid_steer import wheel_speeds
from rover_driver.control.torque_estimate import FirstOrderFilter, shaft_torque_nm

C = DriveConstants()


def test_nmt_heartbeat_emcy_vectors():
    # CiA 301 §7.2.8.3.1.1 "Start remote node": COB-ID 0x000, byte 0 = 0x01 (command specifier),
    # byte 1 = node id
    assert cc.nmt_frame(cc.NMT_START, 5) == (0x000, bytes([0x01, 0x05]))
    # CiA 301 §7.2.8.3.1.3 "Enter pre-operational": command specifier 0x80
    assert cc.nmt_frame(cc.NMT_PRE_OPERATIONAL, 0) == (0x000, bytes([0x80, 0x00]))
    # CiA 301 §7.2.8.3.2.1 heartbeat: COB-ID 0x700 + id, one byte state; 0x05 operational,
    # 0x00 boot-up, 0x7F pre-operational; bit 7 is the (node guarding) toggle bit, ignored for
    # heartbeat
    assert cc.parse_heartbeat(0x705, bytes([0x05])) == (5, "OPERATIONAL")
    assert cc.parse_heartbeat(0x77F, bytes([0x00])) == (127, "BOOTUP")
    assert cc.parse_heartbeat(0x701, bytes([0xFF])) == (1, "PRE-OPERATIONAL")
    assert cc.parse_heartbeat(0x705, bytes([0x05, 0x00])) is None  # wrong length
    assert cc.parse_heartbeat(0x705, bytes([0x06])) is None  # no such state
    assert cc.parse_heartbeat(0x700, bytes([0x05])) is None  # node id 0 is not a node
    # CiA 301 §7.2.7.3.1 EMCY: COB-ID 0x080 + id; bytes 0-1 error code (LE), byte 2 error
    # register (0x1001), bytes 3-7 manufacturer specific. 0x2310 = "continuous over-current"
    # (CiA 402-2 error codes).
    emcy = cc.parse_emcy(0x085, bytes([0x10, 0x23, 0x03, 0, 0, 0, 0, 0]))
    assert emcy == cc.Emergency(5, 0x2310, 0x03, bytes(5))
    assert "current" in emcy.describe()
    assert cc.parse_emcy(0x085, bytes([0x10, 0x23])) is None
    with pytest.raises(ValueError, match="node_id"):
        cc.nmt_frame(cc.NMT_START, 128)


def test_sdo_expedited_download_vectors():
    # CiA 301 §7.2.4.3.3: ccs=1 (0x20) | n<<2 | e=1 (0x02) | s=1 (0x01); n = 4 - data bytes.
    # 0x6060 sub 0 = 10 (1 byte): 0x2F, index 0x6060 LE = 60 60, sub 00, data 0A 00 00 00
    assert cc.sdo_expedited_download(0x6060, 0, 10, 1) == bytes(
        [0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0]
    )
    # 0x1017 sub 0 = 50 ms (UNSIGNED16): 0x2B, 17 10 00, 32 00 00 00
    assert cc.sdo_expedited_download(0x1017, 0, 50, 2) == bytes(
        [0x2B, 0x17, 0x10, 0x00, 0x32, 0, 0, 0]
    )
    # 0x6076 = 170 mN·m (UNSIGNED32): 0x23, 76 60 00, AA 00 00 00
    assert cc.sdo_expedited_download(0x6076, 0, 170, 4) == bytes(
        [0x23, 0x76, 0x60, 0x00, 0xAA, 0, 0, 0]
    )


def test_statusword_and_controlword_coding():
    # CiA 402-2 statusword table (bits 6,5,3,2,1,0), with bit 4 (voltage enabled) and bit 9
    # (remote) set
    assert cia402.decode_statusword(0x0000) is State.NOT_READY_TO_SWITCH_ON
    assert cia402.decode_statusword(0x0250) is State.SWITCH_ON_DISABLED  # x1xx 0000
    assert cia402.decode_statusword(0x0231) is State.READY_TO_SWITCH_ON  # x01x 0001
    assert cia402.decode_statusword(0x0233) is State.SWITCHED_ON  # x01x 0011
    assert cia402.decode_statusword(0x0237) is State.OPERATION_ENABLED  # x01x 0111
    assert cia402.decode_statusword(0x0217) is State.QUICK_STOP_ACTIVE  # x00x 0111
    assert cia402.decode_statusword(0x021F) is State.FAULT_REACTION_ACTIVE  # x0xx 1111
    assert cia402.decode_statusword(0x0208) is State.FAULT  # x0xx 1000
    # CiA 402-2 command coding: shutdown 0x06, switch on 0x07, enable operation 0x0F, fault reset
    # on the rising edge of bit 7
    assert cia402.next_controlword(State.SWITCH_ON_DISABLED) == 0x0006
    assert cia402.next_controlword(State.READY_TO_SWITCH_ON) == 0x0007
    assert cia402.next_controlword(State.SWITCHED_ON) == 0x000F
    assert cia402.next_controlword(State.FAULT, 0x0000) == 0x0080
    # bit 7 must fall before the next edge
    assert cia402.next_controlword(State.FAULT, 0x0080) == 0x0000
    assert cia402.next_controlword(State.QUICK_STOP_ACTIVE) == 0x0000  # transition 12
    # device side: transitions 2, 3, 4, 11, 12, 15, 9, 5
    s = State.SWITCH_ON_DISABLED
    for cw, expected in (
        (0x06, State.READY_TO_SWITCH_ON),
        (0x07, State.SWITCHED_ON),
        (0x0F, State.OPERATION_ENABLED),
        (0x07, State.SWITCHED_ON),
        (0x0F, State.OPERATION_ENABLED),
        (0x02, State.QUICK_STOP_ACTIVE),
        (0x00, State.SWITCH_ON_DISABLED),
    ):
        s = cia402.transition(s, cw)
        assert s is expected, (hex(cw), s)
    assert cia402.transition(State.FAULT, 0x80, 0x00) is State.SWITCH_ON_DISABLED
    assert cia402.transition(State.FAULT, 0x80, 0x80) is State.FAULT  # no rising edge
    assert cia402.transition(State.SWITCH_ON_DISABLED, 0x0F) is State.SWITCH_ON_DISABLED


def test_error_frame_classification():
    # linux/can/error.h: CAN_ERR_BUSOFF 0x40 in the id; CAN_ERR_CRTL 0x04 with data[1]
    # CAN_ERR_CRTL_TX_PASSIVE 0x20
    assert cc.classify_error_frame(0x040, bytes(8)) == {"bus_off"}
    assert cc.classify_error_frame(0x004, bytes([0, 0x20, 0, 0, 0, 0, 0, 0])) == {
        "controller",
        "error_passive",
    }
    assert cc.classify_error_frame(0x0A0, b"") == {"no_ack", "bus_error"}
    assert cc.classify_error_frame(0x000, b"") == frozenset()


def test_per_mille_and_unit_conversions():
    # CiA 402-2 0x6071: per mille of 0x6076. 0.0425 N·m of 0.170 N·m = 250 ‰
    assert cc.to_per_mille(0.0425, 0.170) == 250
    assert cc.to_per_mille(-0.0425, 0.170) == -250
    assert cc.to_per_mille(1e6, 0.170) == 32767  # saturated to INTEGER16
    with pytest.raises(ValueError, match="target"):
        cc.to_per_mille(math.nan, 0.170, "target torque")
    # 7653 motor rpm / 113 = 67.73 rpm = 7.0923 rad/s at the wheel
    assert C.motor_rpm_to_wheel_rad_s(7653) == pytest.approx(7653 / 113 * 2 * math.pi / 60)
    # 2048 counts x 113 = one wheel turn
    assert C.counts_to_wheel_rad(2048 * 113) == pytest.approx(2 * math.pi)
    # wheel torque 3.4578 N·m -> motor 3.4578 / (113 x 0.72) = 0.0425 N·m
    assert C.wheel_torque_to_motor_nm(0.0425 * 113 * 0.72) == pytest.approx(0.0425)


def test_pdo_frames_from_the_eds_through_canopen(request):
    """RPDO1 bytes built by the real master against hand-computed frames (CiA 301 §7.2.2: PDO data
    little-endian in mapping order; mapping per config/cia402_drive.eds: 0x6040 u16, 0x6071 i16)."""
    channel = f"codec-{request.node.name}"
    sniffer = can.Bus(interface="virtual", channel=channel)
    network = canopen.Network(can.Bus(interface="virtual", channel=channel))
    network.connect()
    try:
        master = Cia402Master(network, 3, C)
        master.state = "ready"
        master.command_torque(0.0425 * 113 * 0.72)  # 250 ‰
        master.command_torque(-0.0425 * 113 * 0.72)  # -250 ‰
        master.state = "lost"
        master.command_torque(5.0)  # lost: quick stop (0x0002) and 0
        network.sync.transmit()
        frames = [sniffer.recv(1.0) for _ in range(4)]
        assert [(f.arbitration_id, bytes(f.data)) for f in frames] == [
            (0x203, bytes([0x0F, 0x00, 0xFA, 0x00])),  # 250 = 0x00FA
            (0x203, bytes([0x0F, 0x00, 0x06, 0xFF])),  # -250 = 0xFF06 (two's complement)
            (0x203, bytes([0x02, 0x00, 0x00, 0x00])),
            (0x080, b""),  # CiA 301 §7.2.5: SYNC, COB-ID 0x080, no counter
        ]
        # TPDO2 (0x280 + id): velocity 0x606C i32, current 0x6078 i16, torque 0x6077 i16
        tpdo2 = master.node.tpdo[2]
        data = bytes([0xE5, 0x1D, 0x00, 0x00, 0x8D, 0x00, 0x91, 0x00])  # 7653 rpm, 141 ‰, 145 ‰
        assert decode_pdo(tpdo2, data) == {0x606C: 7653, 0x6078: 141, 0x6077: 145}
        assert decode_pdo(tpdo2, data[:7]) is None
        assert decode_pdo(master.node.tpdo[1], bytes([0x37, 0x02, 0xFF, 0xFF, 0xFF, 0xFF])) == {
            0x6041: 0x0237,
            0x6064: -1,
        }
    finally:
        network.disconnect()
        sniffer.shutdown()


@contextlib.contextmanager
def _ready_master(channel: str, clock: list[float]):
    """(network, master): a Cia402Master for node 3 on a virtual channel, READY since clock[0]
    with an OPERATIONAL heartbeat then (heartbeat timeout 0.25 s); the network closes after."""
    network = canopen.Network(can.Bus(interface="virtual", channel=channel))
    network.connect()
    try:
        master = Cia402Master(network, 3, C, heartbeat_timeout_s=0.25, clock=lambda: clock[0])
        master.state, master.ready_since = "ready", clock[0]
        master.last_heartbeat, master.heartbeat_state = clock[0], "OPERATIONAL"
        yield network, master
    finally:
        network.disconnect()


def test_a_sync_master_blames_the_drive_only_for_unanswered_syncs(request):
    """TPDO2 answers the master's SYNC: a drive is stale when a SYNC older than the timeout is
    unanswered, not when the master's own loop stalled and sent none (at start-up the one-process
    mock stack stalled the wheel loop for ~1 s, and every drive was failed and re-enabled)."""
    from dataclasses import replace

    clock = [10.0]
    with _ready_master(f"stale-{request.node.name}", clock) as (network, master):

        def at(t: float, sync: bool = False, tpdo2: bool = False) -> str | None:
            clock[0] = t
            master.last_heartbeat = t  # the drive keeps heartbeating throughout
            if tpdo2:
                master.feedback = replace(master.feedback, motion_stamp=t)
            if sync:
                master.note_sync()
            return master.check()

        assert at(10.0, sync=True) is None
        assert at(10.2) is None  # the SYNC of 10.0 is 0.2 s old
        assert at(10.3) == "no TPDO2 (velocity/current) for 0.300 s"
        assert at(10.31, tpdo2=True) is None  # answered at last
        # the master stalls 1.5 s (no SYNC sent): the drive's silence is not its fault
        assert at(11.8) is None
        assert at(11.8, sync=True) is None
        assert at(11.81, tpdo2=True) is None
        assert at(11.82, sync=True) is None
        assert at(12.0) is None
        # the SYNC of 11.82 went unanswered
        assert at(12.1) == "no TPDO2 (velocity/current) for 0.280 s"
        # a master that sends no SYNC itself (wheel_torque_node listens to the PID's) keeps the
        # plain rule: no TPDO2 for longer than the timeout since the last one
        listener = Cia402Master(network, 4, C, heartbeat_timeout_s=0.25, clock=lambda: clock[0])
        listener.state, listener.ready_since = "ready", 12.0
        listener.last_heartbeat, listener.heartbeat_state = 12.3, "OPERATIONAL"
        clock[0] = 12.3
        assert listener.check() == "no TPDO2 (velocity/current) for 0.300 s"


def test_the_first_check_after_a_stall_of_the_master_leaves_the_link_to_the_next(request):
    """The master's own process stalls for more than half the heartbeat timeout (wall clock);
    heartbeats the drive sent meanwhile may still be queued. The first check after the stall
    does not judge the link; the next one, a control period later, does: a drive that is really
    silent is lost one period late, and one whose queued heartbeat came in between is not."""
    from dataclasses import replace

    clock = [10.0]
    with _ready_master(f"stall-{request.node.name}", clock) as (_network, master):

        def check_at(t: float, stall_s: float = 0.0) -> str | None:
            time.sleep(stall_s)
            clock[0] = t
            master.feedback = replace(master.feedback, motion_stamp=t)  # TPDO2 keeps coming
            return master.check()

        assert check_at(10.0) is None
        assert check_at(10.3, stall_s=0.15) is None  # heartbeat 0.3 s old, right after a stall
        assert check_at(10.31) == "heartbeat timeout (node 3, 0.310 s > 0.25 s)"
        master.last_heartbeat = 10.6  # the drive heartbeats again
        assert check_at(10.6) is None
        assert check_at(10.9, stall_s=0.15) is None  # another stall
        master.last_heartbeat = 10.9  # the queued heartbeat, delivered in between
        assert check_at(10.91) is None
        # stalls longer than half the timeout between every check: every second check judges
        assert check_at(11.3, stall_s=0.15) is None
        assert check_at(11.31, stall_s=0.15) == "heartbeat timeout (node 3, 0.410 s > 0.25 s)"


def test_skid_steer():
    # v = 0.4 m/s, yaw 1 rad/s, B = 0.46, r = 0.08:
    # left (0.4 - 0.23)/0.08 = 2.125, right 0.63/0.08 = 7.875
    assert wheel_speeds(0.4, 1.0, 0.46, 0.08) == pytest.approx([2.125, 7.875, 2.125, 7.875])
    with pytest.raises(ValueError, match="axle_track_m"):
        wheel_speeds(0.1, 0.0, 0.0, 0.08)


def test_pid_anti_windup_and_limit():
    pid = VelocityPid(PidGains(kp=1.0, ki=10.0, kd=0.0, limit=2.0))
    # large error for 10 s: saturated, integral must not wind up past the limit
    for _ in range(1000):
        out = pid.update(100.0, 0.0, 0.01)
    assert out == 2.0 and pid.integral <= 2.0
    # error reverses: without windup the output leaves saturation on the very next step
    out = pid.update(-1.0, 0.0, 0.01)
    assert out < 2.0
    # P only, below the limit: u = kp·e
    p = VelocityPid(PidGains(kp=0.5, ki=0.0, kd=0.0, limit=10.0))
    assert p.update(3.0, 1.0, 0.01) == pytest.approx(1.0)
    assert p.update(math.nan, 1.0, 0.01) == 0.0 and p.integral == 0.0
    # integral of a constant error e for time t: ki·e·t = 10 x 0.1 x 0.5 = 0.5
    i = VelocityPid(PidGains(kp=0.0, ki=10.0, kd=0.0, limit=10.0))
    for _ in range(50):
        out = i.update(0.1, 0.0, 0.01)
    assert out == pytest.approx(0.5)


def test_torque_estimate_formula_and_filter():
    # T = k_t (I - I0 sign w) N eta = 0.0302 x (2.0 - 0.137) x 113 x 0.72 = 4.5775 N·m
    # (w >> scale: tanh = 1)
    assert shaft_torque_nm(2.0, 1.0, C) == pytest.approx(0.0302 * 1.863 * 113 * 0.72, rel=1e-6)
    assert shaft_torque_nm(2.0, -1.0, C) == pytest.approx(0.0302 * 2.137 * 113 * 0.72, rel=1e-6)
    assert shaft_torque_nm(math.nan, 1.0, C) == 0.0
    f = FirstOrderFilter(0.05)
    f.update(0.0, 0.0)
    for _ in range(5):  # 5 x 10 ms = one time constant: 1 - e^-1 = 0.632
        y = f.update(1.0, 0.01)
    assert y == pytest.approx(1 - math.exp(-1), rel=1e-9)


def test_potentiometer_two_point_calibration():
    cal = PotCalibration(-16000, math.radians(-30), 16000, math.radians(30), -30000, 30000)
    assert cal.angle_rad(0) == pytest.approx(0.0)
    assert cal.angle_rad(8000) == pytest.approx(math.radians(15))
    assert cal.angle_rad(-16000) == pytest.approx(math.radians(-30))
    assert cal.angle_rad(30001) is None and cal.angle_rad(-32768) is None
    assert cal.raw_for(math.radians(15)) == pytest.approx(8000)
    with pytest.raises(ValueError, match="raw_2"):
        PotCalibration(5, 0.0, 5, 1.0, -10, 10)


def test_sdo_nmt_heartbeat_on_the_wire_match_hand_vectors(request):
    """What canopen + the simulated drive really send, against CiA 301 vectors."""
    from can_fixtures import SimBus, Sniffer

    bus = SimBus("codec-wire")
    sniffer = Sniffer(bus.channel)
    network = canopen.Network(can.Bus(interface="virtual", channel=bus.channel))
    network.connect()
    try:
        bus.drive(3)
        master = Cia402Master(network, 3, C)
        master.node.sdo[0x6060].raw = 10
        master.node.sdo[0x1017].raw = 50
        master.node.nmt.send_command(cc.NMT_START)
        deadline = time.monotonic() + 2.0
        while (
            not any(c == 0x703 and d == bytes([0x05]) for _, c, d in sniffer.snapshot())
            and time.monotonic() < deadline
        ):
            time.sleep(0.01)
        frames = [(c, d) for _, c, d in sniffer.snapshot()]
        # CiA 301 §7.2.4.3.3: expedited download request (0x600 + id) and its response 0x60
        # (0x580 + id)
        assert (0x603, cc.sdo_expedited_download(0x6060, 0, 10, 1)) in frames
        assert (0x603, cc.sdo_expedited_download(0x1017, 0, 50, 2)) in frames
        assert (0x583, bytes([0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0])) in frames
        # CiA 301 §7.2.8.3.1.1 start remote node 3, then its heartbeat 0x703 [0x05] (operational)
        assert (0x000, bytes([0x01, 0x03])) in frames
        assert (0x703, bytes([0x05])) in frames
        # the boot-up message (0x703 [0x00]) came first (CiA 301 §7.2.8.3.2.2)
        assert frames.index((0x703, bytes([0x00]))) < frames.index((0x000, bytes([0x01, 0x03])))
    finally:
        network.disconnect()
        sniffer.close()
        bus.close()
