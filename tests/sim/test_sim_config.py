"""createsim:// URL parameters: parsing, defaults, clear errors, and a mission file behind the port."""

from __future__ import annotations

import math

import pytest
import serial

from create_vc.sim import SimConfig
from tests.support.sim import ask, open_sim, read_for


def test_every_url_parameter_parses() -> None:
    config = SimConfig.from_query(
        "model=create1&mission=m.yaml&seed=7&clock=realtime&start=1,2,90&radius=0.2&box=0,0,1,1&box=3,3,2,2"
        "&baud=19200&gain_left=1.03&gain_right=0.98&scale_left=1.02&scale_right=0.99&slip=0.01&latency=0.015&steps=1&accel=2"
        "&remainder=keep&angle_scale=0.324056&drop_rate=0.001&corrupt_rate=0.002&in_drop_rate=0.003"
        "&in_corrupt_rate=0.004&text_every=2&text_at=1.5&text_at=0.5&stop_stream_at=5&disconnect_at=8"
        "&cliff_at=3:right&wheel_drop_at=4:caster&mode_offset=1&battery_capacity=2500&battery_charge=2000"
        "&timeout_cap=3&tx_buffer=128"
    )
    assert config.model == "create1" and config.mission == "m.yaml" and config.seed == 7
    assert config.clock == "realtime" and config.radius_m == 0.2
    assert config.start == pytest.approx((1.0, 2.0, math.pi / 2))
    assert config.boxes == ((0, 0, 1, 1), (2, 2, 3, 3))
    assert (config.baud, config.gain_left, config.gain_right, config.slip_std) == (19200, 1.03, 0.98, 0.01)
    assert (config.scale_left, config.scale_right) == (1.02, 0.99)
    assert (config.latency_s, config.speed_steps, config.motor_accel_mps2) == (0.015, True, 2.0)
    assert (config.remainder, config.angle_scale) == ("keep", 0.324056)
    assert (config.drop_rate, config.corrupt_rate, config.in_drop_rate, config.in_corrupt_rate) == (
        0.001, 0.002, 0.003, 0.004)  # fmt: skip
    assert (config.text_every_s, config.text_at_s) == (2.0, (0.5, 1.5))
    assert (config.stop_stream_at_s, config.disconnect_at_s) == (5.0, 8.0)
    assert (config.cliff_at_s, config.cliff_sensor, config.wheel_drop_at_s, config.wheel_drop_wheel) == (
        3.0, "right", 4.0, "caster")  # fmt: skip
    assert config.mode_report_offset == 1
    assert (config.battery_capacity_mah, config.battery_charge_mah) == (2500, 2000)
    assert (config.timeout_cap_s, config.tx_buffer_bytes) == (3.0, 128)
    assert SimConfig.from_query("") == SimConfig()


@pytest.mark.parametrize(
    ("query", "named"),
    [
        ("slip=lots", "'slip'"),
        ("nap=1", "'nap'"),
        ("sleep=-1", "'sleep'"),
        ("model=roomba", "'model'"),
        ("baud=12345", "'baud'"),
        ("box=1,2,3", "'box'"),
        ("start=1", "'start'"),
        ("drop_rate=2", "'drop_rate'"),
        ("cliff_at=3:middle", "'cliff_at'"),
        ("seed=1&seed=2", "'seed'"),
        ("accel=0", "'accel'"),
        ("scale_left=-1", "'scale_left'"),
        ("latency=nan", "'latency'"),
    ],
)
def test_bad_parameters_are_one_clear_error_naming_the_parameter(query: str, named: str) -> None:
    with pytest.raises(ValueError, match=named) as error:
        SimConfig.from_query(query)
    assert "\n" not in str(error.value)
    with pytest.raises(serial.SerialException, match=named):
        serial.serial_for_url(f"createsim://?{query}", baudrate=115200)


def test_a_url_with_a_host_or_path_is_refused() -> None:
    with pytest.raises(serial.SerialException, match="query"):
        serial.serial_for_url("createsim://create2", baudrate=115200)


MISSION = """\
robot: {model: create1, radius: 0.2, max_speed: 0.3, accel: 0.2, decel: 0.2, min_turn_radius: 0.3}
world:
  boundary: [[0, 0], [3, 0], [3, 2], [0, 2]]
  obstacles:
    - [[1.5, 0.5], [2.0, 0.5], [2.0, 1.5], [1.5, 1.5]]
start: {x: 0.5, y: 1.0, heading: 0}
goal: {x: 2.5, y: 1.5}
"""


def test_mission_file_gives_walls_start_radius_and_model(tmp_path) -> None:
    path = tmp_path / "room.yaml"
    path.write_text(MISSION)
    port = serial.serial_for_url(f"createsim://?mission={path}", baudrate=57600, timeout=0.1)
    sim = port.sim
    assert sim.model.value == "create1" and sim.physics.radius_m == 0.2
    assert (sim.truth.x_m, sim.truth.y_m) == (0.5, 1.0)
    port.write(bytes([128, 131, 137, 0, 200, 0x80, 0]))
    read_for(port, 8.0)
    assert sim.truth.x_m == pytest.approx(1.5 - 0.2, abs=0.002)  # stopped at the obstacle
    assert ask(port, bytes([142, 7]), 1) == bytes([3])
    # start= overrides the mission's start; an unknown mission file is a clear error.
    other = open_sim("create1", mission=str(path), start="2.5,1.0,180")
    assert (other.sim.truth.x_m, other.sim.truth.heading_rad) == (2.5, pytest.approx(math.pi))
    with pytest.raises(serial.SerialException, match="nope.yaml"):
        serial.serial_for_url("createsim://?mission=nope.yaml", baudrate=57600)


def test_reopening_the_port_keeps_the_same_robot() -> None:
    port = open_sim("create2")
    port.write(bytes([128, 131]))
    sim = port.sim
    port.close()
    port.open()
    assert port.sim is sim and ask(port, bytes([142, 35]), 1) == bytes([2])


def test_lockstep_read_timeout_none_is_capped_and_timeout_zero_never_waits() -> None:
    port = open_sim("create2", timeout=None, timeout_cap=2)
    assert port.read(1) == b"" and port.clock.now() == pytest.approx(2.0)
    port.timeout = 0
    port.write(bytes([128, 142, 35]))
    assert port.read(1) == b"" and port.clock.now() == pytest.approx(2.0)  # not arrived yet, no wait
    port.clock.sleep(0.001)
    assert port.in_waiting == 1 and port.read(1) == bytes([1])


def test_realtime_clock_follows_the_wall_clock() -> None:
    import time

    port = open_sim("create2", clock="realtime", timeout=5.0)
    port.write(bytes([128, 142, 35]))
    assert port.read(1) == bytes([1])
    assert port.clock.kind == "realtime" and port.sim.time_s > 0.0
    port.timeout = 0.1
    t0 = time.monotonic()
    assert port.read(1) == b""
    assert time.monotonic() - t0 >= 0.09  # a timeout never ends early
