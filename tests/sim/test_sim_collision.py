"""Contact with walls and obstacles: the disc stops at contact, the bump bits follow the side."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from create_vc.mission import Pose, World
from create_vc.sim import Simulator
from create_vc.sim.world import Room, bump_side
from tests.support.sim import ask, open_sim, read_for

ROOM = World(boundary=((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)), obstacles=())


def _sim(heading_deg: float, **kwargs) -> Simulator:
    return Simulator("create2", ROOM, Pose(1.0, 1.0, math.radians(heading_deg)), **kwargs)


def _drive(sim: Simulator, command: bytes, seconds: float) -> None:
    sim.receive(command)
    sim.clock.sleep(seconds)


@pytest.mark.parametrize(
    ("heading_deg", "bits"),
    [(0.0, 0b11), (5.0, 0b11), (30.0, 0b01), (-30.0, 0b10), (60.0, 0b10)],  # 60°: the top wall, on the left
)
def test_head_on_and_glancing_hits_set_the_bump_bits_of_their_side(heading_deg: float, bits: int) -> None:
    sim = _sim(heading_deg)
    # The right wall is at x = 2, the top one at y = 2. Drive until the disc touches, then ask packet 7.
    _drive(sim, bytes([128, 131, 137, 0, 200, 0x80, 0]), 8.0)
    truth = sim.truth
    assert max(truth.x_m, truth.y_m) == pytest.approx(2.0 - 0.17, abs=0.002)
    assert truth.in_contact
    sim.take_output()
    sim.receive(bytes([142, 7]))
    sim.clock.sleep(0.01)
    assert sim.take_output() == bytes([bits])  # bit0 right, bit1 left
    assert (truth.bump_left, truth.bump_right) == (bool(bits & 2), bool(bits & 1))


def test_the_disc_never_enters_the_wall_and_the_wheels_keep_turning() -> None:
    sim = _sim(0.0)
    _drive(sim, bytes([128, 131, 137, 0, 200, 0x80, 0]), 10.0)
    room = Room(ROOM)
    assert min(room.nearest(t.x_m, t.y_m)[0] for t in sim.trace) >= 0.17 - 1e-9
    assert sim.truth.left_mps == pytest.approx(0.1995)  # pushing against the wall, slipping
    assert sim.truth.speed_mps == 0.0  # while the body stands still against it
    assert max(t.speed_mps for t in sim.trace) == pytest.approx(0.1995)  # it drove at wheel speed before


def test_backing_away_clears_the_bumpers_and_turning_in_contact_is_allowed() -> None:
    sim = _sim(0.0)
    _drive(sim, bytes([128, 131, 137, 0, 200, 0x80, 0]), 6.0)
    assert sim.truth.bump_left and sim.truth.bump_right
    _drive(sim, bytes([137, 0, 100, 0, 1]), 1.0)  # spin CCW in contact: the disc may turn
    assert sim.truth.heading_rad > 0.5
    assert sim.truth.bump_right and not sim.truth.bump_left  # the wall is now on the right
    _drive(sim, bytes([137, 0xFF, 0x38, 0x80, 0]), 1.0)  # back away
    assert not sim.truth.in_contact and not sim.truth.bump_left and not sim.truth.bump_right


def test_an_unmapped_box_from_the_url_stops_the_robot() -> None:
    port = open_sim("create2", box="1.0,-0.5,1.5,0.5")
    port.write(bytes([128, 131, 137, 0, 200, 0x80, 0]))
    read_for(port, 8.0)
    assert port.sim.truth.x_m == pytest.approx(1.0 - 0.17, abs=0.002)
    assert ask(port, bytes([142, 7]), 1) == bytes([3])


def test_add_obstacle_during_a_run_and_custom_radius() -> None:
    sim = Simulator("create1", None, Pose(0.0, 0.0, 0.0), robot_radius_m=0.2)
    _drive(sim, bytes([128, 131, 137, 0, 200, 0x80, 0]), 1.0)
    x_then = sim.truth.x_m
    sim.add_obstacle(((x_then + 0.5, -1.0), (x_then + 0.5, 1.0)))  # a wall segment 0.5 m ahead
    sim.clock.sleep(5.0)
    assert sim.truth.x_m == pytest.approx(x_then + 0.5 - 0.2, abs=0.002)
    assert sim.truth.in_contact


def test_bump_side_thresholds() -> None:
    assert bump_side(0, 0, 0, 1, 0) == (True, True)
    assert bump_side(0, 0, 0, math.cos(0.2), math.sin(0.2)) == (True, False)
    assert bump_side(0, 0, 0, math.cos(-0.2), math.sin(-0.2)) == (False, True)
    assert bump_side(0, 0, 0, -1, 0.1) == (False, False)  # behind the axle: no bumper there


@settings(max_examples=25, deadline=None)
@given(
    commands=st.lists(
        st.tuples(st.integers(-500, 500), st.integers(-500, 500), st.floats(0.05, 1.5)),
        min_size=1,
        max_size=8,
    ),
    heading=st.floats(-math.pi, math.pi),
)
def test_random_driving_never_penetrates_walls_or_obstacles(commands, heading) -> None:
    world = World(
        boundary=((0.0, 0.0), (3.0, 0.0), (3.0, 2.0), (0.0, 2.0)),
        obstacles=(((1.5, 0.8), (2.0, 0.8), (2.0, 1.2), (1.5, 1.2)),),
    )
    sim = Simulator("create2", world, Pose(0.6, 1.0, heading))
    sim.receive(bytes([128, 132]))
    for right, left, seconds in commands:
        wheels = right.to_bytes(2, "big", signed=True) + left.to_bytes(2, "big", signed=True)
        sim.receive(bytes([145]) + wheels)
        sim.clock.sleep(seconds)
    room = Room(world)
    assert min(room.nearest(t.x_m, t.y_m)[0] for t in sim.trace) >= 0.17 - 1e-9
