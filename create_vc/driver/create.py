"""The Open Interface client: one `Create` owns one serial port and speaks SI units to its callers.

Only this layer knows millimetres and opcodes. It never sends motion on its own (refreshing a drive is
the executive's job), but every way out of a `with Create(...)` block, exceptions and Ctrl-C included,
stops the wheels and leaves the robot in Passive, unless ``detach()`` was called: that leaves a Create 1
playing its OI script (``send_raw``/``read_exact`` carry the script bytes; create_vc.script.upload).

One-shot reads while a stream runs: the stream is paused (150 0), the bytes still in flight are fed to
the stream parser (so no frame is lost), the input is flushed, the Query List is sent and its reply read,
and the stream is resumed (150 1). The stall clock restarts at the resume, so the pause itself never
counts as a stall. Each such read costs about one stream period plus the reply.

Create 1 odometry (odometry.py): its default stream carries no 19/20 (every read drops the fractions,
so 15 ms reads hide slow turns); read_frame() instead queries 19 every ``odometry_read_s`` (default
0.5 s) and 20 every ``angle_read_s`` (default 3 s), each varied over 0.75..1.25 of itself, together with
every packet of the stream, and hands that reply out as a frame of its own (``SensorFrame.queried``), so
the safety packets are never silent for long: at most 35 ms between frames on the simulator, plus the
link's one-way latency (the stall check's grace covers the resume). Between reads the odometry
dead-reckons each frame from the commands. A reply that is short or implausible (a Query List reply has
no checksum) is not used: its interval keeps the prediction. A stream that includes 19/20 (or a group
holding them) is read every frame instead, as before; ``odometry_read_s=0`` turns the queries off.
start_stream() on Create 1 first reads 19/20 once, so counts from before the first command (a robot
pushed by hand) are only a baseline.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from typing import Any

import serial

from create_vc.driver.clock import Clock, clock_for
from create_vc.driver.errors import ConnectionLost, ModeError, NoAnswer, StreamStalled, no_answer_message
from create_vc.driver.frames import SensorFrame, StreamStats
from create_vc.driver.modes import ModeReader
from create_vc.driver.motion import (
    MAX_SPEED_MPS,
    STOP,
    DriveCommand,
    drive_command,
    drive_direct_command,
    spin_command,
)
from create_vc.driver.odometry import Odometry, Pose2D, Truncation
from create_vc.errors import DeviceError, InputError
from firmware_protocol import commands
from firmware_protocol.models import DEFAULT_BAUD, Mode, Model, as_model, baud_code
from firmware_protocol.packets import is_valid_id, reply_size
from firmware_protocol.sensors import decode_query, decode_reply
from firmware_protocol.stream import ParserStats, StreamParser, frame_size

#: The OI's stream period (both specs: the robot updates its data every 15 ms).
STREAM_PERIOD_S = 0.015
#: A stream is stalled after this many periods without a valid frame (DESIGN.md safety rules).
STALL_PERIODS = 3
#: Wait after Start before the first query: the Arduino report in oi_facts §1 used 100 ms; the OI acts
#: within one 15 ms cycle, so 50 ms leaves margin without slowing connects.
START_SETTLE_S = 0.05
#: Wait after a mode command before reading packet 35 back (about one OI cycle plus margin).
MODE_SETTLE_S = 0.03
#: Handshake attempts (each waits ``timeout_s`` for the one-byte reply).
CONNECT_ATTEMPTS = 3
#: Create 1: read distance/angle (19/20) this often while streaming (s). Longer reads bound the hidden
#: drift better (1 degree per read) but leave longer stretches to the prediction. The angle, whose
#: truncation hides a slow turn, is read less often than the distance (``angle_read_s``).
ODOMETRY_READ_S = 0.5
ANGLE_READ_S = 3.0
#: Where on the tick grid a read's counters end, relative to a frame's arrival stamp (s). The robot's
#: exact instant is not observable from the host; -2 ms was chosen on the simulator, where it leaves the
#: perfect-wheel missions within 4 mm (0 ms: up to 11 mm; no grid at all: up to 18 mm).
READ_STAMP_OFFSET_S = -0.002
#: A queried 19/20 beyond what wheels at this speed (m/s) could do, plus a margin, is taken as corrupt.
_PLAUSIBLE_WHEEL_MPS = 0.8
_ODOMETRY_IDS = (19, 20)

#: Default stream sets: bumps/drops, cliffs, battery, OI mode, requested velocities, and on Create 2 the
#: encoders (47 bytes per frame). Create 1's distance/angle (19/20) are queried rarely instead (41 bytes).
DEFAULT_STREAM_IDS: dict[Model, tuple[int, ...]] = {
    Model.CREATE1: (7, 9, 10, 11, 12, 22, 23, 24, 25, 26, 35, 39, 40, 41, 42),
    Model.CREATE2: (7, 9, 10, 11, 12, 22, 23, 24, 25, 26, 35, 39, 40, 41, 42, 43, 44),
}
#: The group holding every packet of a model: 6 (ids 7..42) on Create 1, 100 (ids 7..58) on Create 2.
ALL_SENSORS_GROUP: dict[Model, int] = {Model.CREATE1: 6, Model.CREATE2: 100}
#: Song slot beep() overwrites: the last Create 1 slot; 3 on Create 2, valid on every firmware reading.
BEEP_SONG: dict[Model, int] = {Model.CREATE1: 15, Model.CREATE2: 3}
#: LED bits by name, per model (oi_facts.md §2.2).
LED_BITS: dict[Model, dict[str, int]] = {
    Model.CREATE1: {"play": 0b0010, "advance": 0b1000},
    Model.CREATE2: {"debris": 0b0001, "spot": 0b0010, "dock": 0b0100, "check_robot": 0b1000},
}

_PORT_ERRORS = (serial.SerialException, OSError)


def stream_budget_bytes(baud: int) -> int:
    """Whole bytes a serial line moves in one 15 ms stream period (10 bits per byte with 8N1)."""
    return int(baud * STREAM_PERIOD_S / 10.0)


class Create:
    """An iRobot Create 1 or Create 2 over its Open Interface; see the module docstring.

    ``port`` is a device path or pyserial URL (opened with ``serial.serial_for_url`` at ``baud``, default
    the model's: 57600 on Create 1, 115200 on Create 2) or an open pyserial port, which the Create then
    owns, sets to that baud, and closes. ``clock`` defaults to the port's ``clock`` attribute (the
    simulated port's time), else the monotonic wall clock; every wait goes through it. ``remainder``
    says whether Create 1 firmware drops ("drop", the default) or keeps the fractions of packets 19/20;
    ``odometry_read_s`` is how often a Create 1 stream queries them (0: never, the stream alone).
    """

    def __init__(
        self,
        port: str | serial.SerialBase,
        model: str | Model = "create2",
        baud: int | None = None,
        *,
        clock: Clock | None = None,
        timeout_s: float = 0.1,
        wheel_base_m: float | None = None,
        left_scale: float = 1.0,
        right_scale: float = 1.0,
        mode_report_workaround: bool | None = None,
        remainder: Truncation = "drop",
        odometry_read_s: float = ODOMETRY_READ_S,
        angle_read_s: float = ANGLE_READ_S,
    ) -> None:
        try:
            self.model = as_model(model)
            if baud is not None:
                baud_code(baud)
            self.odometry = Odometry(self.model, wheel_base_m, left_scale, right_scale, truncation=remainder)
        except ValueError as error:
            raise InputError(str(error)) from None
        if not timeout_s > 0:
            raise InputError(f"timeout_s must be positive, got {timeout_s!r}")
        if not (math.isfinite(odometry_read_s) and odometry_read_s >= 0):
            raise InputError(f"odometry_read_s must be 0 or more seconds, got {odometry_read_s!r}")
        if not (math.isfinite(angle_read_s) and angle_read_s >= odometry_read_s):
            raise InputError(f"angle_read_s must be at least odometry_read_s, got {angle_read_s!r}")
        self.odometry_read_s = float(odometry_read_s)
        self.angle_read_s = float(angle_read_s)
        self.timeout_s = float(timeout_s)
        self.baud = baud if baud is not None else DEFAULT_BAUD[self.model]
        if isinstance(port, str):
            self.port_name = port
            try:
                self._port: Any = serial.serial_for_url(port, baudrate=self.baud, timeout=self.timeout_s)
            except (*_PORT_ERRORS, ValueError) as error:
                raise DeviceError(f"cannot open {port}: {_open_failure(error)}") from None
        else:
            self._port = port
            self.port_name = str(getattr(port, "name", None) or getattr(port, "port", None) or port)
            try:
                port.baudrate = self.baud
                port.timeout = self.timeout_s
            except (*_PORT_ERRORS, ValueError) as error:
                raise DeviceError(f"cannot configure {self.port_name}: {_one_line(error)}") from None
        self.clock: Clock = clock if clock is not None else clock_for(self._port)
        self._modes = ModeReader(mode_report_workaround)
        self._read_timeout: float | None = self.timeout_s
        self._connected = False
        self._closed = False
        self._detached = False
        self.last_command: DriveCommand | None = None
        # Stream state.
        self._parser: StreamParser | None = None
        self._stream_ids: tuple[int, ...] = ()
        self._frame_bytes = 0
        self._streaming = False
        self._pending: deque[SensorFrame] = deque()
        self._last_frame_s = 0.0
        self._stall_grace_s = 0.0  # extra wait for the first frame after a Stream or Resume request
        self._old_stats = ParserStats()
        self._stream_mode_raw: int | None = None  # packet 35 of the last checksummed stream frame
        # Odometry bookkeeping: clock time of the last reading fed to it.
        self._odometry_time_s: float | None = None
        self._frames_consecutive = False  # the last odometry reading was a frame of the running stream
        self._odometry_read_due_s: float | None = None  # Create 1: next query of 19/20 (None: none)
        self._angle_read_due_s = 0.0  # Create 1: the next odometry read that includes 20
        self._counters_read_s: dict[int, float] = {}  # clock time 19 / 20 were last read (reset then)
        self._read_phase = [0.0, 0.0]
        self._tick_s: float | None = None  # a robot tick time (the last stream frame's, less its transmit)
        self.odometry_reads = 0  # Create 1: queries of 19/20 used / rejected while streaming
        self.odometry_reads_rejected = 0

    # --- lifecycle ---------------------------------------------------------------------------------

    def __enter__(self) -> Create:
        try:
            self.connect()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def connected(self) -> bool:
        """True once the handshake succeeded and until close()."""
        return self._connected and not self._closed

    def connect(self) -> None:
        """Start the OI and check that the robot answers with its mode (packet 35); NoAnswer if it does not.

        Also pauses any stream an earlier session left running, so the handshake reply is not buried in
        frames. Afterwards the robot is verified to be in Passive.
        """
        self._check_open()
        raw = None
        for _ in range(CONNECT_ATTEMPTS):
            self._write(commands.start())
            self._write(commands.pause_resume(False))
            self.clock.sleep(START_SETTLE_S)
            self._flush_input()
            self._write(commands.query_list(self.model, [35]))
            data = self._read_exact(1)
            if len(data) == 1 and self._modes.decode(data[0], checked=False) is not None:
                raw = data[0]
                break
        if raw is None:
            raise NoAnswer(no_answer_message(self.port_name, self.model.value, self.baud))
        self._connected = True
        self._set_mode(Mode.PASSIVE, commands.start(), "Start", first_raw=raw)

    def close(self) -> None:
        """Stop the wheels, stop the stream and go to Passive, then close the port; never raises.

        Sends Drive Direct 0 (145 0 0 0 0), Pause Stream (150 0) and Start (128, -> Passive). It does not
        send Create 2's Stop (173): that turns the OI off, and the next session would then need Start
        at the default baud again; Passive is the documented resting state. Closing twice does nothing.
        After detach() it sends nothing and only closes the port.
        """
        if self._closed:
            return
        self._closed = True
        self._streaming = False
        port = self._port
        # After detach() the robot is left as it is (a Create 1 playing its script): nothing is sent.
        goodbye = () if self._detached else (STOP.encode(), commands.pause_resume(False), commands.start())
        try:
            for data in goodbye:
                try:
                    port.write(data)
                except Exception:  # noqa: BLE001 - a dead port must not stop the remaining steps
                    pass
            try:
                port.flush()
                # Give the robot (or the lockstep simulator's time) a moment to act before the port goes.
                self.clock.sleep(MODE_SETTLE_S)
            except Exception:  # noqa: BLE001
                pass
        finally:  # even if a second Ctrl-C lands here
            try:
                port.close()
            except Exception:  # noqa: BLE001
                pass

    def detach(self) -> None:
        """Leave the robot running its script: close() will close the port WITHOUT stopping the wheels.

        Use only for Create 1 scripts, right after Play Script (153), so that letting go of the port
        does not send Drive Direct 0 / Pause Stream / Start, which would stop the script the user
        started. Nothing on the host can stop the robot afterwards; it cannot be undone.
        """
        self._detached = True

    @property
    def detached(self) -> bool:
        """True after detach(): close() sends nothing to the robot."""
        return self._detached

    # --- raw bytes (Create 1 scripts) ---------------------------------------------------------------

    def send_raw(self, data: bytes, *, flush_input: bool = False) -> None:
        """Write OI command bytes as they are (Script 152, Play 153, Show Script 154, ...); no checks.

        The driver does not interpret them: ``last_command``, the odometry's idea of the wheels and the
        stream state are not updated. ``flush_input`` first discards unread input, so that a reply read
        next with read_exact() belongs to these bytes. Refused while a stream runs (frames would mix in).
        """
        self._check_open()
        self._check_no_stream("send_raw")
        if flush_input:
            self._flush_input()
        self._write(bytes(data))
        try:
            self._port.flush()
        except _PORT_ERRORS as error:
            raise self._lost("writing", error) from None

    def read_exact(self, size: int, timeout_s: float | None = None) -> bytes:
        """Read ``size`` bytes, waiting at most ``timeout_s`` of clock time (default: the port timeout).

        Returns fewer bytes only when the time ran out, so the caller can say what was missing (for
        instance a Show Script reply). ConnectionLost on a port failure; refused while a stream runs.
        """
        if size < 0:
            raise ValueError(f"size must be at least 0, got {size}")
        wait_s = self.timeout_s if timeout_s is None else float(timeout_s)
        if not wait_s > 0:
            raise ValueError(f"timeout_s must be positive, got {timeout_s!r}")
        self._check_open()
        self._check_no_stream("read_exact")
        return self._read_exact(size, wait_s)

    def set_host_baud(self, baud: int) -> None:
        """Change the host side's serial rate only (nothing is sent): link recovery (driver/stop.py) tries
        the known bauds after a corrupted byte may have become a Baud (129) command on the robot."""
        baud_code(baud)
        self._check_open()
        try:
            self._port.baudrate = baud
        except _PORT_ERRORS as error:
            raise self._lost("setting the baud", error) from None
        self.baud = baud

    def _check_no_stream(self, what: str) -> None:
        if self._streaming:
            raise RuntimeError(f"{what}() while a sensor stream runs: call stop_stream() first")

    # --- modes -------------------------------------------------------------------------------------

    def mode(self) -> Mode:
        """The robot's OI mode from packet 35, corrected for the +1 report of some 6xx firmware."""
        raw = self._mode_raw()
        mode = self._modes.decode(raw, checked=False)
        if mode is None:
            raise ModeError(f"robot on {self.port_name} reported OI mode value {raw}, which is no mode")
        return mode

    def passive(self) -> None:
        """Start (128): Passive; sensors only, no actuators."""
        self._set_mode(Mode.PASSIVE, commands.start(), "Start")

    def safe(self) -> None:
        """Safe (131): full control; on a cliff, wheel drop or charger the firmware stops, goes Passive."""
        self._set_mode(Mode.SAFE, commands.safe(), "Safe")

    def full(self) -> None:
        """Full (132): full control with the firmware's safety checks off."""
        self._set_mode(Mode.FULL, commands.full(), "Full")

    @property
    def mode_offset(self) -> int:
        """The correction applied to packet 35 reports (1 once +1 firmware was detected)."""
        return self._modes.offset

    def _set_mode(self, expected: Mode, command: bytes, name: str, first_raw: int | None = None) -> None:
        if first_raw is None:
            self._write(command)
            self.clock.sleep(MODE_SETTLE_S)
            raw = self._mode_raw()
        else:
            raw = first_raw
        if self._modes.decode(raw, checked=False) == expected:
            return
        suspect = self._modes.suspects_offset(raw, expected)
        # Re-send once: a lost byte or a slow mode change looks like a mismatch on the first read.
        self._write(command)
        self.clock.sleep(MODE_SETTLE_S)
        second = self._mode_raw()
        if suspect and second == raw:
            self._modes.confirm_offset()  # two consistent expected+1 reports: +1 firmware (modes.py)
        seen = self._modes.decode(second, checked=False)
        if seen == expected:
            return
        seen_text = seen.name.capitalize() if seen is not None else f"invalid value {second}"
        hint = ""
        if expected is not Mode.PASSIVE:
            hint = "; the robot refuses or leaves Safe on a dropped wheel, a cliff or a charger"
        raise ModeError(
            f"robot on {self.port_name} reports mode {seen_text} after {name} was sent "
            f"(expected {expected.name.capitalize()}){hint}"
        )

    def _mode_raw(self) -> int:
        data = self._exchange(commands.query_list(self.model, [35]), 1, "Query List [35]")
        return data[0]

    # --- motion ------------------------------------------------------------------------------------

    def drive(self, speed_mps: float, radius_m: float) -> DriveCommand:
        """Drive (137) at mean speed ``speed_mps`` around a centre ``radius_m`` to the left (negative: right).

        Speed is rounded to mm/s and clamped to +-0.5 m/s. ``radius_m = +-math.inf`` is straight; beyond
        +-2 m the radius is sent as +-2000 mm (the firmware's largest arc, sign kept, so nothing jumps to
        straight); below 1 mm it is refused with ValueError (use spin()). Returns the values sent.
        """
        return self._send_motion(drive_command(speed_mps, radius_m))

    def spin(self, speed_mps: float) -> DriveCommand:
        """Turn in place, each wheel at ``|speed_mps|`` (clamped to 0.5 m/s); positive = counter-clockwise."""
        return self._send_motion(spin_command(speed_mps))

    def drive_direct(self, left_mps: float, right_mps: float) -> DriveCommand:
        """Drive Direct (145): each wheel's speed, rounded to mm/s and clamped to +-0.5 m/s."""
        return self._send_motion(drive_direct_command(left_mps, right_mps))

    def stop(self) -> DriveCommand:
        """Stop both wheels (Drive Direct 0, 0)."""
        return self._send_motion(STOP)

    def _send_motion(self, command: DriveCommand) -> DriveCommand:
        self._check_open()
        self._write(command.encode())
        self.last_command = command
        left, right = command.wheel_speeds_mps(self.odometry.wheel_base_m)
        self.odometry.command(*_reachable(left, right))
        return command

    # --- LEDs and songs ----------------------------------------------------------------------------

    def leds(self, *, power_color: int = 0, power_intensity: int = 0, **named: bool) -> None:
        """LEDs (139): power LED colour (0 green..255 red) and intensity, plus the model's named LEDs.

        Names: Create 1 ``play``, ``advance``; Create 2 ``debris``, ``spot``, ``dock``, ``check_robot``.
        Acts in Safe and Full only (the firmware ignores it in Passive).
        """
        names = LED_BITS[self.model]
        bits = 0
        for name, on in named.items():
            if name not in names:
                raise ValueError(f"{self.model.value} has no LED {name!r}; it has {', '.join(names)}")
            bits |= names[name] if on else 0
        self._check_open()
        self._write(commands.leds(self.model, bits, power_color, power_intensity))

    def define_song(self, number: int, notes: Sequence[tuple[int, float]]) -> None:
        """Song (140): store 1..16 (MIDI note, duration in s) pairs; durations round to 1/64 s (max ~4 s)."""
        converted: list[tuple[int, int]] = []
        for i, (note, duration_s) in enumerate(notes):
            ticks = round(float(duration_s) * 64.0)
            if not 1 <= ticks <= 255:
                raise ValueError(f"notes[{i}] duration must be 1/64 s..255/64 s, got {duration_s!r}")
            converted.append((note, ticks))
        data = commands.song(number, converted, self.model)
        self._check_open()
        self._write(data)

    def play_song(self, number: int) -> None:
        """Play (141) a defined song; acts in Safe and Full only."""
        self._check_open()
        self._write(commands.play(number, self.model))

    def beep(self) -> None:
        """A short beep (an eighth-second C5) in the beep song slot (Create 1: 15, Create 2: 3)."""
        self.define_song(BEEP_SONG[self.model], [(72, 0.125)])
        self.play_song(BEEP_SONG[self.model])

    # --- one-shot sensing --------------------------------------------------------------------------

    def query(self, ids: Sequence[int]) -> dict[int, int]:
        """Query List (149) of packets or groups: member id -> value. DeviceError on a short reply."""
        ids = self._checked_ids(ids)
        size = sum(reply_size(self.model, pid) for pid in ids)
        data = self._exchange(commands.query_list(self.model, ids), size, f"Query List {ids}")
        return self._absorb(decode_query(self.model, ids, data))

    def read_sensors(self, packet_id: int) -> dict[int, int]:
        """Sensors (142) for one packet or group: member id -> value."""
        (packet_id,) = self._checked_ids([packet_id])
        data = self._exchange(
            commands.sensors(self.model, packet_id), reply_size(self.model, packet_id), f"Sensors {packet_id}"
        )
        return self._absorb(decode_reply(self.model, packet_id, data))

    def read_all(self) -> dict[int, int]:
        """Every packet of the model in one read (group 6 on Create 1, group 100 on Create 2)."""
        return self.read_sensors(ALL_SENSORS_GROUP[self.model])

    def _checked_ids(self, ids: Sequence[int]) -> list[int]:
        checked = list(ids)
        if not checked:
            raise ValueError("ids must name at least one sensor packet")
        for pid in checked:
            if isinstance(pid, bool) or not isinstance(pid, int) or not is_valid_id(self.model, pid):
                raise ValueError(f"{pid!r} is not a sensor packet or group on {self.model.value}")
        return checked

    def _exchange(self, request: bytes, size: int, what: str, *, allow_short: bool = False) -> bytes:
        """Send a request and read exactly ``size`` reply bytes, pausing a running stream around it.

        A short reply is a DeviceError unless ``allow_short`` (then the caller gets what came).
        """
        self._check_open()
        paused = self._streaming
        if paused:
            self._pause_for_query()
        else:
            self._flush_input()
        try:
            self._write(request)
            data = self._read_exact(size)
        finally:
            if paused:
                self._write(commands.pause_resume(True))
                self._restart_stall_clock()
        if len(data) < size and not allow_short:
            raise DeviceError(
                f"short reply from the robot on {self.port_name} to {what}: {len(data)} of {size} bytes "
                f"within {self.timeout_s:g} s"
            )
        return data

    def _pause_for_query(self) -> None:
        """Pause the stream and hand the frames still in flight to the parser, until the line is quiet.

        The OI acts on the pause within one cycle and a frame already started still has to arrive, so
        the line must stay silent for a period plus a frame's transmit time; with a slow link (USB
        latency) that takes longer, up to ``timeout_s``.
        """
        self._write(commands.pause_resume(False))
        quiet_s = STREAM_PERIOD_S + self._frame_bytes * 10.0 / self.baud + 0.005
        give_up = self.clock.now() + self.timeout_s + quiet_s
        while True:
            self.clock.sleep(quiet_s)
            waiting = self._in_waiting()
            if not waiting or self.clock.now() > give_up:
                break
            self._parse(self._read(waiting, 0.0))
        self._flush_input()

    # --- streaming ---------------------------------------------------------------------------------

    def start_stream(self, ids: Sequence[int] | None = None) -> None:
        """Stream (148) ``ids`` every 15 ms (default: DEFAULT_STREAM_IDS); InputError if a frame won't fit.

        A frame must fit one period at the port's baud (172 bytes at 115200, 86 at 57600, 28 at 19200),
        or the robot's output falls behind and frames corrupt.
        """
        chosen = self._checked_ids(ids if ids is not None else DEFAULT_STREAM_IDS[self.model])
        size = frame_size(self.model, chosen)
        budget = stream_budget_bytes(self.baud)
        if size > budget:
            raise InputError(
                f"a stream of packets {chosen} needs {size} bytes per 15 ms frame but {self.baud} baud "
                f"carries {budget}; stream fewer packets or use a higher baud"
            )
        data = commands.stream(self.model, chosen)
        self._check_open()
        sparse = (
            self.model is Model.CREATE1
            and self.odometry_read_s > 0
            and not any(pid in chosen for pid in (*_ODOMETRY_IDS, 1, 2, 6))
        )
        if sparse:
            self._start_odometry_interval()
        self._odometry_read_due_s = self.clock.now() + self._next_read_interval(0) if sparse else None
        self._angle_read_due_s = self.clock.now() + self._next_read_interval(1)
        self._flush_input()
        self._write(data)
        self._retire_parser()
        self._parser = StreamParser(self.model, expected_ids=chosen)
        self._stream_ids = tuple(chosen)
        self._frame_bytes = size
        self._streaming = True
        self._pending.clear()
        self._restart_stall_clock()

    def stop_stream(self) -> None:
        """Pause the stream (150 0); frames not yet read are discarded."""
        self._check_open()
        self._write(commands.pause_resume(False))
        self._streaming = False
        self._pending.clear()
        self._odometry_read_due_s = None

    def _start_odometry_interval(self) -> None:
        """Read 19/20 before a Create 1 stream starts, so the first interval starts now.

        Counts from before any command (since power-on, a robot pushed by hand) are a baseline only.
        """
        values = self.query(_ODOMETRY_IDS) if self.odometry.commanded else None
        if values is None:
            self._exchange(commands.query_list(self.model, _ODOMETRY_IDS), 4, "Query List [19, 20]")
            self._odometry_time_s = self.clock.now()
            self._counters_read_s = dict.fromkeys(_ODOMETRY_IDS, self._odometry_time_s)

    def _read_odometry(self) -> None:
        """Create 1: query 19 (and 20 when due) with every packet of the stream; the reply is a frame."""
        angle = self.clock.now() >= self._angle_read_due_s
        counters = _ODOMETRY_IDS if angle else _ODOMETRY_IDS[:1]
        ids = [*self._stream_ids, *counters]
        size = sum(reply_size(self.model, pid) for pid in ids)
        data = self._exchange(commands.query_list(self.model, ids), size, "Query List", allow_short=True)
        now = self.clock.now()
        self._odometry_read_due_s = now + self._next_read_interval(0)
        if angle:
            self._angle_read_due_s = now + self._next_read_interval(1)
        # The robot's counters move at its 15 ms ticks: the reply holds the motion up to the last tick
        # before the query was served. Frames are stamped on arrival (tick + their transmit time), so
        # the read is stamped on that grid too, or the interval would claim up to a tick of motion that
        # belongs to the next one.
        stamp = now
        if self._tick_s is not None:
            served = now - size * 10.0 / self.baud
            ticks = math.floor((served - self._tick_s) / STREAM_PERIOD_S + 1e-6)
            stamp = self._tick_s + ticks * STREAM_PERIOD_S + self._frame_bytes * 10.0 / self.baud
            stamp = min(now, stamp + READ_STAMP_OFFSET_S)
        dt = 0.0 if self._odometry_time_s is None else max(stamp - self._odometry_time_s, 0.0)
        since = {pid: now - self._counters_read_s.get(pid, now) for pid in counters}
        values = decode_query(self.model, ids, data) if len(data) == size else None
        bad = (
            counters
            if values is None
            else tuple(p for p in counters if not self._plausible(p, values[p], since[p]))
        )
        last_mode = self._stream_mode_raw
        if values is not None and last_mode is not None and 35 in values and values[35] != last_mode:
            bad = counters  # the reply (no checksum) disagrees with the last checksummed frame: corrupt
        if bad:
            self.odometry_reads_rejected += 1
            self.odometry.skip_read(dt, bad)  # the robot reset those counters: keep the prediction
            self._odometry_time_s = stamp
            self._frames_consecutive = False
            for pid in bad:
                self._counters_read_s[pid] = now
        if values is None:
            return
        self.odometry_reads += 1
        # Only the counters feed the odometry: the reply's copies of the safety packets (mode, bumps,
        # cliffs) have no checksum, so they are no grounds for any decision (the executive skips them).
        self._absorb({pid: values[pid] for pid in counters if pid not in bad}, read_time_s=stamp)
        self._pending.append(
            SensorFrame(time_s=now, values=values, mode_offset=self._modes.offset, queried=True)
        )

    def _next_read_interval(self, which: int) -> float:
        """The distance (0) or angle (1) read interval, varied over 0.75..1.25 of its setting by a
        golden-ratio sequence (deterministic).

        Steady motion over equal intervals would leave the same truncated fraction in every read; varied
        intervals spread the fractions, so the odometry's gain fit averages them out instead of keeping
        the same bias.
        """
        self._read_phase[which] = (self._read_phase[which] + 0.6180339887498949) % 1.0
        base = self.odometry_read_s if which == 0 else self.angle_read_s
        return base * (0.75 + 0.5 * self._read_phase[which])

    def _plausible(self, packet: int, value: int, since_s: float) -> bool:
        """Whether a queried 19 (mm) or 20 (degrees) is within what the wheels could do in ``since_s``."""
        reach_m = _PLAUSIBLE_WHEEL_MPS * since_s + 0.02
        if packet == 19:
            return abs(value) <= reach_m * 1000.0
        return abs(value) <= math.degrees(2.0 * reach_m / self.odometry.wheel_base_m)

    @property
    def streaming(self) -> bool:
        return self._streaming

    @property
    def stream_ids(self) -> tuple[int, ...]:
        """The packets of the current (or last) stream, in frame order."""
        return self._stream_ids

    @property
    def stream_stats(self) -> StreamStats:
        """Frames, corrupt frames (well-formed, bad checksum: libcreate's count) and garbage bytes skipped."""
        total = ParserStats(**self._old_stats.as_dict())
        if self._parser is not None:
            for key, value in self._parser.stats.as_dict().items():
                setattr(total, key, getattr(total, key) + value)
        return StreamStats(
            frames=total.frames, corrupt_frames=total.bad_checksums, bytes_skipped=total.bytes_skipped
        )

    @property
    def parser_stats(self) -> ParserStats:
        """The current stream parser's full statistics (rejected candidates by reason)."""
        return self._parser.stats if self._parser is not None else ParserStats()

    def read_frame(self) -> SensorFrame:
        """The next valid stream frame; StreamStalled after 3 periods (45 ms) without one, ConnectionLost on
        a port failure. ``odometry`` is updated from every frame as it is parsed (so never behind this one).

        After a StreamStalled the stall clock restarts, so a caller that keeps waiting gets 3 more periods.
        The first frame after start_stream() or a one-shot read's resume may take ``timeout_s`` longer
        (the request has to reach the robot first).
        """
        self._check_open()
        if not self._streaming or self._parser is None:
            raise RuntimeError("read_frame() needs a running stream: call start_stream() first")
        due = self._odometry_read_due_s
        if not self._pending and due is not None and self.clock.now() >= due:
            self._read_odometry()
        deadline = self._last_frame_s + STALL_PERIODS * STREAM_PERIOD_S + self._stall_grace_s
        while not self._pending:
            remaining = deadline - self.clock.now()
            # Always look at what is already buffered, even past the deadline: a late caller is no stall.
            data = self._read(self._wanted_bytes(), max(remaining, 0.0))
            if data:
                self._parse(data)
            if not self._pending and self.clock.now() >= deadline:
                self._last_frame_s = self.clock.now()
                self._stall_grace_s = 0.0
                raise StreamStalled(
                    f"no valid sensor frame from the robot on {self.port_name} for "
                    f"{STALL_PERIODS * STREAM_PERIOD_S * 1000:.0f} ms ({STALL_PERIODS} stream periods)"
                )
        return self._pending.popleft()

    def _wanted_bytes(self) -> int:
        waiting = self._in_waiting()
        if waiting:
            return waiting
        assert self._parser is not None
        missing = self._frame_bytes - self._parser.buffered
        return missing if missing > 0 else 1

    def _parse(self, data: bytes) -> None:
        """Feed stream bytes to the parser; queue each valid frame and apply it to the odometry at once.

        Odometry sees frames in arrival order, before any one-shot read that follows them, so readings
        of 19/20 and the encoders reach it in the order the robot took them.
        """
        if self._parser is None:
            return
        frames = self._parser.feed(data)
        if frames:
            now = self.clock.now()
            for frame in frames:
                values = frame.values
                if 35 in values:
                    self._modes.decode(values[35])  # a raw 4 latches the +1 correction
                    self._stream_mode_raw = values[35]
                self._pending.append(SensorFrame(time_s=now, values=values, mode_offset=self._modes.offset))
                self._absorb(values, now)
            self._tick_s = now - self._frame_bytes * 10.0 / self.baud
            self._last_frame_s = now
            self._stall_grace_s = 0.0

    def _restart_stall_clock(self) -> None:
        self._frames_consecutive = False  # the next frame follows a pause, not a 15 ms cycle
        self._last_frame_s = self.clock.now()
        self._stall_grace_s = self.timeout_s

    def _retire_parser(self) -> None:
        if self._parser is not None:
            for key, value in self._parser.stats.as_dict().items():
                setattr(self._old_stats, key, getattr(self._old_stats, key) + value)
            self._parser = None

    # --- odometry ----------------------------------------------------------------------------------

    @property
    def pose(self) -> Pose2D:
        """The odometry pose (``odometry.pose``)."""
        return self.odometry.pose

    def _absorb(
        self, values: dict[int, int], time_s: float | None = None, *, read_time_s: float | None = None
    ) -> dict[int, int]:
        """Feed a reading to the odometry (every read of 19/20 resets them on the robot, so none is lost).

        Consecutive stream frames are one OI cycle apart on the robot, so their interval is taken as
        exactly 15 ms whatever their arrival jitter or batching on the host; any other reading (a
        one-shot read, the first frame after a (re)start) uses the clock time since the last reading.
        """
        stream_frame = time_s is not None
        now = self.clock.now() if time_s is None else time_s
        if read_time_s is not None:
            now = read_time_s
        for pid in _ODOMETRY_IDS:
            if pid in values:
                self._counters_read_s[pid] = now
        if 35 in values:
            # Called for one-shot replies (no checksum): a lone corrupted 4 must not latch the +1 mode
            # workaround (stream frames were decoded, checksummed, in _parse already).
            mode = self._modes.decode(values[35], checked=stream_frame)
            if mode in (Mode.OFF, Mode.PASSIVE):
                self.odometry.command(0.0, 0.0)  # the firmware stops the wheels in Passive
        dead_reckon = stream_frame and self._odometry_read_due_s is not None and not Odometry.uses(values)
        if Odometry.uses(values) or dead_reckon:
            # Dead reckoning between Create 1 reads takes the clock's time (a lost frame must not lose
            # time from the prediction the next read is compared with).
            if stream_frame and self._frames_consecutive and not dead_reckon:
                dt = STREAM_PERIOD_S
            else:
                dt = 0.0 if self._odometry_time_s is None else max(now - self._odometry_time_s, 0.0)
            if Odometry.uses(values):
                self.odometry.update(values, dt)
            else:  # a Create 1 frame between reads of 19/20
                self.odometry.predict(dt)
            self._odometry_time_s = now
            self._frames_consecutive = stream_frame
        return values

    # --- port I/O ----------------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise DeviceError(f"the connection to {self.port_name} is closed")

    def _lost(self, action: str, error: BaseException) -> ConnectionLost:
        return ConnectionLost(
            f"lost the connection to the robot on {self.port_name} while {action}: {_one_line(error)}"
        )

    def _write(self, data: bytes) -> None:
        try:
            self._port.write(data)
        except _PORT_ERRORS as error:
            raise self._lost("writing", error) from None

    def _read(self, size: int, timeout_s: float) -> bytes:
        try:
            if self._read_timeout != timeout_s:
                self._port.timeout = timeout_s
                self._read_timeout = timeout_s
            return bytes(self._port.read(size))
        except _PORT_ERRORS as error:
            raise self._lost("reading", error) from None

    def _read_exact(self, size: int, timeout_s: float | None = None) -> bytes:
        """Up to ``size`` bytes, waiting at most ``timeout_s`` (default the port's) of clock time in total."""
        deadline = self.clock.now() + (self.timeout_s if timeout_s is None else timeout_s)
        data = b""
        while len(data) < size:
            remaining = deadline - self.clock.now()
            if remaining <= 0:
                break
            data += self._read(size - len(data), remaining)
        return data

    def _in_waiting(self) -> int:
        try:
            return int(self._port.in_waiting)
        except _PORT_ERRORS as error:
            raise self._lost("reading", error) from None

    def _flush_input(self) -> None:
        try:
            self._port.reset_input_buffer()
        except _PORT_ERRORS as error:
            raise self._lost("flushing input", error) from None


def _reachable(left_mps: float, right_mps: float) -> tuple[float, float]:
    """Wheel speeds scaled down together (keeping the arc) to the 0.5 m/s a wheel can reach.

    An assumption about the firmware for tight Drive arcs, used only by the odometry's prediction.
    """
    fastest = max(abs(left_mps), abs(right_mps))
    if not math.isfinite(fastest):
        return 0.0, 0.0
    scale = MAX_SPEED_MPS / fastest if fastest > MAX_SPEED_MPS else 1.0
    return left_mps * scale, right_mps * scale


def _open_failure(error: BaseException) -> str:
    """Why a port would not open, in words a user can act on."""
    errno = getattr(error, "errno", None)
    if errno == 2:
        return "no such device; check the path (ls /dev/ttyUSB* /dev/ttyACM*) and the USB cable"
    if errno == 13:
        return "permission denied; join the group owning the device (often dialout) and log in again"
    if errno == 16:
        return "the device is busy; another program has it open"
    return _one_line(error)


def _one_line(error: BaseException) -> str:
    text = " ".join(str(error).split())
    return text or type(error).__name__
