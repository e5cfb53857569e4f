"""The simulated CiA 402 drive's safety functions, driven by raw CAN frames written by hand.

References (independent of the code under test):
- CiA 301: object 0x1016 sub n = producer node id << 16 | consumer time [ms]; monitoring starts
  at the first heartbeat; on expiry EMCY 0x8130 ("life guard error or heartbeat error") with
  error register bit 0 (generic) + bit 4 (communication) = 0x11; EMCY "error reset" = code 0.
- CiA 402-2 statusword codes (bit 4 voltage enabled, bit 9 remote as this drive sets them):
  SWITCH ON DISABLED 0x0240, OPERATION ENABLED 0x0237, QUICK STOP ACTIVE 0x0217, FAULT 0x0218.
- CiA 402-2 controlword commands: shutdown 0x06, switch on 0x07, enable operation 0x0F, quick
  stop 0x0B (bit 2 clear), disable voltage 0x00, fault reset = bit 7 rising edge (0x80).
- 0x6007: 0 no action, 1 fault, 2 disable voltage, 3 quick stop; 0x605A: 1 / 2 ramp on 0x6084 /
  0x6085 then SWITCH ON DISABLED, 5 / 6 the same ramps then stay in QUICK STOP ACTIVE.
- The drive's constants (rover_driver DriveConstants defaults, maxon RE 40 + GP 42 C 113:1):
  rated torque 0.170 N m, k_t 0.0302 N m/A, I_0 0.137 A, N = 113, eta = 0.72; velocity units are
  motor rpm, so a ramp of D rpm/s decelerates the wheel at D / (113 * 60 / 2 pi) rad/s^2.
- Newton for the wheel plant J dw/dt = T_shaft - T_load (viscous friction set to 0): at rest the
  holding torque equals the load; a saturated drive delivers k_t (I_max + I_0) N eta when turning
  backwards, I_max = 0x6072 x rated torque / k_t.
"""

from __future__ import annotations

import math
import threading

import pytest

from rover_mock.devices.cia402_drive import WheelPlant

pytestmark = pytest.mark.timeout(120)

NODE = 3
MASTER = 0x7F
CONSUMER_MS = 400
DT_S = 0.01  # the drive's sync_period_s: one plant step per SYNC
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)
GEAR = 113.0
WHEEL_TORQUE_LIMIT_NM = 0.170 * GEAR * 0.72  # 0x6072 = 1000 per mille of the rated torque
FRICTION_NM = 0.0302 * 0.137 * GEAR * 0.72  # k_t I_0 N eta

SOD, OE, QSA, FAULT = 0x0240, 0x0237, 0x0217, 0x0218
CW_SHUTDOWN, CW_SWITCH_ON, CW_ENABLE, CW_QUICK_STOP, CW_DISABLE_VOLTAGE, CW_FAULT_RESET = (
    0x06,
    0x07,
    0x0F,
    0x0B,
    0x00,
    0x80,
)
EMCY_HEARTBEAT = bytes([0x30, 0x81, 0x11, 0, 0, 0, 0, 0])
EMCY_OVER_CURRENT = bytes([0x10, 0x23, 0x03, 0, 0, 0, 0, 0])
EMCY_RESET = bytes(8)


def wheel_decel_rad_s2(rpm_s: float) -> float:
    return rpm_s / (GEAR * RPM_PER_RAD_S)


class Recorder:
    """Per plant step (one per SYNC): (state name, wheel speed, wheel angle, shaft torque)."""

    def __init__(self, drive) -> None:
        self.rows: list[tuple[str, float, float, float]] = []
        self._cond = threading.Condition()
        drive.on_step.append(self._hook)

    def _hook(self, drive) -> None:
        with self._cond:
            self.rows.append(
                (
                    drive.state.name,
                    drive.plant.velocity_rad_s,
                    drive.plant.position_rad,
                    drive.shaft_torque_nm,
                )
            )
            self._cond.notify_all()

    def run(self, master, steps: int) -> list[tuple[str, float, float, float]]:
        """Send ``steps`` SYNC frames and wait until the drive has stepped for each."""
        with self._cond:
            target = len(self.rows) + steps
        for _ in range(steps):
            master.sync()
        with self._cond:
            assert self._cond.wait_for(lambda: len(self.rows) >= target, 30.0), len(self.rows)
            return self.rows[target - steps : target]


class Heartbeats:
    """The master's heartbeat every 20 ms (well inside the consumer time) while in the block."""

    def __init__(self, master) -> None:
        self.master = master
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            self.master.heartbeat(MASTER)
            self._stop.wait(0.02)

    def __enter__(self) -> "Heartbeats":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(1.0)


def enable(master, node: int = NODE, mode: int = 10) -> None:
    """NMT start, mode of operation 0x6060, then shutdown / switch on / enable operation."""
    master.nmt(0x01, node)
    master.sdo_write(node, 0x6060, 0, mode, 1)
    for word in (CW_SHUTDOWN, CW_SWITCH_ON, CW_ENABLE):
        master.controlword(node, word)
    assert master.statusword(node) == OE


def test_eds_lists_the_safety_objects():
    import canopen

    from rover_common.config import config_path

    od = canopen.import_od(str(config_path("cia402_drive.eds")))
    consumer = od[0x1016]
    assert isinstance(consumer, canopen.objectdictionary.ODArray)
    assert consumer[0].default == 2 and consumer[0].access_type == "const"
    for sub in (1, 2):  # UNSIGNED32, rw, disabled by default
        assert consumer[sub].data_type == 0x0007 and consumer[sub].access_type == "rw"
        assert consumer[sub].default == 0
    expected = {  # index: (data type, default): INTEGER16 = 0x0003, UNSIGNED32 = 0x0007
        0x6007: (0x0003, 1),
        0x605A: (0x0003, 2),
        0x6084: (0x0007, 10000),
        0x6085: (0x0007, 10000),
    }
    for index, (data_type, default) in expected.items():
        var = od[index]
        assert (var.data_type, var.default, var.access_type) == (data_type, default, "rw"), index


@pytest.mark.parametrize(
    ("option", "state_after"),
    [(0, OE), (1, FAULT), (2, SOD), (3, QSA)],
    ids=["no_action", "fault", "disable_voltage", "quick_stop"],
)
def test_heartbeat_loss_sends_emcy_8130_and_executes_0x6007(sim_bus, option, state_after):
    bus, master = sim_bus
    bus.drive(NODE)
    # 0x1016 sub 1 = 0x007F0190 (producer 0x7F, 400 ms): 23 16 10 01 90 01 7F 00
    answer = master.sdo_download(NODE, 0x1016, 1, (MASTER << 16) | CONSUMER_MS, 4)
    assert answer == bytes([0x60, 0x16, 0x10, 0x01, 0, 0, 0, 0])
    master.sdo_write(NODE, 0x6007, 0, option, 2)  # 2B 07 60 00 ..
    master.sdo_write(NODE, 0x605A, 0, 6, 2)  # quick stop: ramp, then stay in QUICK STOP ACTIVE
    enable(master)
    # monitoring starts at the first heartbeat: none sent yet, so no EMCY however long we wait
    mark = master.mark()
    assert master.wait_frame(0x080 + NODE, mark, timeout_s=2 * CONSUMER_MS / 1000.0) is None
    last = 0.0
    for _ in range(10):
        last = master.heartbeat(MASTER)
        threading.Event().wait(0.02)
    emcy = master.wait_frame(0x080 + NODE, mark, timeout_s=CONSUMER_MS / 1000.0 + 10.0)
    assert emcy is not None, "no EMCY after the heartbeat stopped"
    timestamp, data = emcy
    assert data == EMCY_HEARTBEAT
    assert timestamp - last >= CONSUMER_MS / 1000.0 - 0.005  # not before the consumer time
    assert master.statusword(NODE) == state_after
    assert master.sdo_read(NODE, 0x1001) == b"\x11"  # generic + communication
    if option == 1:
        assert master.sdo_read(NODE, 0x603F) == bytes([0x30, 0x81])
    # the heartbeat comes back: the communication error is resolved (EMCY error reset) unless a
    # fault is latched; the state stays where the reaction put it
    mark = master.mark()
    with Heartbeats(master):
        reset = master.wait_frame(0x080 + NODE, mark, timeout_s=1.0 if option == 1 else 10.0)
        if option == 1:
            assert reset is None
            assert master.statusword(NODE) == FAULT  # latched: no way out but a fault reset
        else:
            assert reset is not None and reset[1] == EMCY_RESET
            assert master.statusword(NODE) == state_after
            assert master.sdo_read(NODE, 0x1001) == b"\x00"


def test_a_stalled_consumer_takes_the_heartbeats_queued_meanwhile_before_it_judges(sim_bus):
    """The mock's process stalls (its consumer's lock held past the consumer time) while the
    master's heartbeat is on its way; that heartbeat reaches the consumer just after the stall.
    A real drive's consumer, on its own timer, saw it in time: no EMCY. A master that then stays
    silent is still caught, one consumer time after the heartbeat."""
    bus, master = sim_bus
    drive = bus.drive(NODE)
    master.sdo_download(NODE, 0x1016, 1, (MASTER << 16) | CONSUMER_MS, 4)
    enable(master)
    with Heartbeats(master):
        threading.Event().wait(0.2)
    mark = master.mark()
    with drive._hb_lock:  # the stall, from within 20 ms of the last heartbeat
        threading.Event().wait(CONSUMER_MS / 1000.0 + 0.1)
    threading.Event().wait(0.01)  # the monitor has the lock again, the heartbeat is still queued
    last = master.heartbeat(MASTER)
    emcy = master.wait_frame(0x080 + NODE, mark, timeout_s=CONSUMER_MS / 1000.0 + 10.0)
    assert emcy is not None, "no EMCY after the master went silent"
    timestamp, data = emcy
    assert data == EMCY_HEARTBEAT
    assert timestamp - last >= CONSUMER_MS / 1000.0 - 0.005  # not the stall's expiry


def test_consumer_entry_with_a_duplicate_producer_is_refused(sim_bus):
    bus, master = sim_bus
    bus.drive(NODE)
    master.sdo_write(NODE, 0x1016, 1, (MASTER << 16) | CONSUMER_MS, 4)
    answer = master.sdo_download(NODE, 0x1016, 2, (MASTER << 16) | 200, 4)
    # abort 0x06040043 (general parameter incompatibility), little endian
    assert answer == bytes([0x80, 0x16, 0x10, 0x02, 0x43, 0x00, 0x04, 0x06])


@pytest.mark.parametrize("index, value", [(0x605A, 3), (0x605A, 9), (0x6007, 4), (0x6007, -1)])
def test_unsupported_option_codes_are_refused(sim_bus, index, value):
    bus, master = sim_bus
    bus.drive(NODE)
    answer = master.sdo_download(NODE, index, 0, value, 2)
    # abort 0x06090030 (value range of parameter exceeded)
    assert answer == bytes([0x80, index & 0xFF, index >> 8, 0, 0x30, 0x00, 0x09, 0x06])


def test_quick_stop_6_ramps_at_0x6085_and_holds_zero_speed_under_load(sim_bus):
    bus, master = sim_bus
    drive = bus.drive(NODE, plant=WheelPlant(inertia_kg_m2=0.21, viscous_nm_s_per_rad=0.0))
    rec = Recorder(drive)
    master.sdo_write(NODE, 0x605A, 0, 6, 2)
    master.sdo_write(NODE, 0x6085, 0, 5000, 4)  # 23 85 60 00 88 13 00 00
    enable(master)
    drive.plant.velocity_rad_s = 10.0
    rec.run(master, 1)
    omega0 = drive.velocity_rad_s
    master.controlword(NODE, CW_QUICK_STOP)
    assert master.statusword(NODE) == QSA
    decel = wheel_decel_rad_s2(5000)
    ramp_steps = math.ceil(omega0 / (decel * DT_S))
    rows = rec.run(master, ramp_steps + 100)
    speeds = [r[1] for r in rows]
    k70 = next(k for k, w in enumerate(speeds) if w <= 0.7 * omega0)
    k20 = next(k for k, w in enumerate(speeds) if w <= 0.2 * omega0)
    # the speed falls at the 0x6085 ramp: 0.5 omega0 in 0.5 omega0 / decel, to within 2 steps
    assert abs((k20 - k70) * DT_S - 0.5 * omega0 / decel) <= 2 * DT_S
    assert all(r[0] == "QUICK_STOP_ACTIVE" for r in rows)
    assert abs(speeds[-1]) < 0.01 * omega0
    # a load below the torque limit (a slope): the drive's speed loop holds the wheel
    drive.plant.load_torque_nm = 5.0
    rows = rec.run(master, 300)
    last = rows[-100:]
    # at rest the no-load friction k_t I_0 N eta flips with the sign of the speed each step: the
    # speed stays within the one-step change it causes, F dt / J, and the wheel does not roll
    assert max(abs(r[1]) for r in last) <= FRICTION_NM * DT_S / 0.21
    assert abs(last[-1][2] - last[0][2]) < 1e-3  # no roll over the last second
    mean_torque = sum(r[3] for r in last) / len(last)
    assert mean_torque == pytest.approx(5.0, abs=0.01)  # static balance: torque = load
    assert master.statusword(NODE) == QSA
    # a load above the limit: the torque saturates at the limit and the wheel rolls back
    drive.plant.load_torque_nm = 20.0
    rows = rec.run(master, 30)[10:]
    saturated_nm = WHEEL_TORQUE_LIMIT_NM + FRICTION_NM  # turning backwards: + I_0
    assert rows[-1][3] == pytest.approx(saturated_nm, rel=1e-9)
    accel = (rows[-1][1] - rows[0][1]) / ((len(rows) - 1) * DT_S)
    assert accel == pytest.approx((saturated_nm - 20.0) / 0.21, rel=1e-6)
    # 0x605A = 6: enable operation leaves QUICK STOP ACTIVE (transition 16)
    drive.plant.load_torque_nm = 0.0
    master.controlword(NODE, CW_ENABLE)
    assert master.statusword(NODE) == OE


@pytest.mark.parametrize(
    ("option", "ramp_index"), [(1, 0x6084), (2, 0x6085)], ids=["slow_down", "quick_stop"]
)
def test_quick_stop_1_2_ramp_then_switch_on_disabled(sim_bus, option, ramp_index):
    bus, master = sim_bus
    drive = bus.drive(NODE, plant=WheelPlant(inertia_kg_m2=0.21, viscous_nm_s_per_rad=0.0))
    rec = Recorder(drive)
    master.sdo_write(NODE, 0x605A, 0, option, 2)
    master.sdo_write(NODE, 0x6084, 0, 4000, 4)
    master.sdo_write(NODE, 0x6085, 0, 8000, 4)
    enable(master)
    drive.plant.velocity_rad_s = 5.0
    rec.run(master, 1)
    omega0 = drive.velocity_rad_s
    master.controlword(NODE, CW_QUICK_STOP)
    rows = rec.run(master, 10)
    assert all(r[0] == "QUICK_STOP_ACTIVE" for r in rows)
    # 0x605A = 1 / 2: enable operation does not leave QUICK STOP ACTIVE (no transition 16)
    master.controlword(NODE, CW_ENABLE)
    assert master.statusword(NODE) == QSA
    decel = wheel_decel_rad_s2(4000 if ramp_index == 0x6084 else 8000)
    ramp_steps = math.ceil(omega0 / (decel * DT_S))
    rows = rows + rec.run(master, ramp_steps + 20)
    first_sod = next(k for k, r in enumerate(rows) if r[0] == "SWITCH_ON_DISABLED")
    # SWITCH ON DISABLED when the ramp reaches zero (step index from 0: ramp_steps - 1)
    assert abs(first_sod - (ramp_steps - 1)) <= 1
    assert all(r[0] == "SWITCH_ON_DISABLED" for r in rows[first_sod:])
    assert master.statusword(NODE) == SOD


def test_fault_latches_until_a_fault_reset_edge(sim_bus):
    bus, master = sim_bus
    drive = bus.drive(NODE, plant=WheelPlant())
    rec = Recorder(drive)
    enable(master)
    master.controlword(NODE, CW_FAULT_RESET | CW_ENABLE)  # bit 7 already set before the fault
    mark = master.mark()
    drive.inject_fault(0x2310)
    emcy = master.wait_frame(0x080 + NODE, mark)
    assert emcy is not None and emcy[1] == EMCY_OVER_CURRENT
    assert master.statusword(NODE) == FAULT
    assert master.sdo_read(NODE, 0x603F) == bytes([0x10, 0x23])
    # bit 7 still set is no edge; no other command and no time leaves FAULT
    for word in (
        CW_FAULT_RESET | CW_ENABLE,
        CW_ENABLE,
        CW_SHUTDOWN,
        CW_SWITCH_ON,
        CW_DISABLE_VOLTAGE,
    ):
        master.controlword(NODE, word)
        rows = rec.run(master, 20)
        assert all(r[0] == "FAULT" for r in rows)
        assert master.statusword(NODE) == FAULT
    mark = master.mark()
    master.controlword(NODE, CW_FAULT_RESET)  # 0 -> 1: transition 15
    assert master.statusword(NODE) == SOD
    reset = master.wait_frame(0x080 + NODE, mark)
    assert reset is not None and reset[1] == EMCY_RESET
    assert master.sdo_read(NODE, 0x603F) == b"\x00\x00"


def test_profile_velocity_quick_stop_ramps_the_demand_and_disable_voltage_deenergises(sim_bus):
    """Mode 3 (the pitch drive): RPDO2 = controlword + target velocity 0x60FF (type 255: applied
    on reception). 0x605A = 6: the demand ramps to zero at 0x6085 and the drive stays powered in
    QUICK STOP ACTIVE; disable voltage then switches the power stage off (no drive)."""
    bus, master = sim_bus
    drive = bus.drive(NODE, plant=WheelPlant())
    rec = Recorder(drive)
    master.sdo_write(NODE, 0x605A, 0, 6, 2)
    master.sdo_write(NODE, 0x6083, 0, 10000, 4)
    master.sdo_write(NODE, 0x6085, 0, 5000, 4)
    enable(master, mode=3)

    def rpdo2(word: int, rpm: int) -> None:
        master.send(
            0x300 + NODE, word.to_bytes(2, "little") + rpm.to_bytes(4, "little", signed=True)
        )

    rpdo2(CW_ENABLE, 3000)
    rec.run(master, 40)  # 3000 rpm at 10000 rpm/s: reached after 30 steps
    rpm_of = GEAR * RPM_PER_RAD_S
    assert drive.target_velocity_rad_s * rpm_of == pytest.approx(3000.0, rel=1e-9)
    rpdo2(CW_QUICK_STOP, 3000)
    rows = rec.run(master, 30)
    assert all(r[0] == "QUICK_STOP_ACTIVE" for r in rows)
    # 5000 rpm/s x 10 ms = 50 rpm per step: 1500 rpm after 30 steps
    assert drive.target_velocity_rad_s * rpm_of == pytest.approx(1500.0, abs=1e-6)
    rec.run(master, 40)
    assert drive.target_velocity_rad_s == 0.0
    assert drive.power_stage_on and master.statusword(NODE) == QSA
    rpdo2(CW_DISABLE_VOLTAGE, 3000)
    assert master.statusword(NODE) == SOD
    assert not drive.power_stage_on and drive.target_velocity_rad_s == 0.0
