"""`create-vc ports`: the serial ports of this computer, what they probably are, and which answer as a Create.

Listing uses pyserial's ``serial.tools.list_ports`` (USB vendor/product ids, the driver's description).
``--probe`` opens each port and runs the driver's handshake (wake pulse, Start, Query of packet 35) at
each rate a Create is found at (115200, 57600, 19200), without switching any robot's rate; a robot that
answers is left in Passive. ``--port`` adds devices or pyserial URLs that the listing does not show.
"""

from __future__ import annotations

from dataclasses import dataclass

import typer

from create_vc.cli.app import app
from firmware_protocol.models import Model
from firmware_protocol.robot_spec import FOUND_BAUDS, model_at_baud

#: USB vendor:product ids of the serial adapters people use with a Create (the iRobot cable is FTDI).
KNOWN_ADAPTERS: dict[tuple[int, int], str] = {
    (0x0403, 0x6001): "FTDI FT232R USB serial (like the iRobot Create 2 cable)",
    (0x0403, 0x6015): "FTDI FT231X USB serial (like the iRobot Create 2 cable)",
    (0x0403, 0x6010): "FTDI FT2232 USB serial",
    (0x067B, 0x2303): "Prolific PL2303 USB serial (older Create 1 cables)",
    (0x10C4, 0xEA60): "Silicon Labs CP210x USB serial",
    (0x1A86, 0x7523): "WCH CH340 USB serial",
}
#: Vendors whose adapters are USB serial bridges, for products not listed above.
KNOWN_VENDORS: dict[int, str] = {0x0403: "FTDI", 0x067B: "Prolific", 0x10C4: "Silicon Labs", 0x1A86: "WCH"}
#: Rates probed, most likely first (Create 2 default, Create 1 default, the 19200 of BRC/button resets).
PROBE_BAUDS = FOUND_BAUDS


@dataclass(frozen=True)
class PortInfo:
    """One serial port as listed: device path, what it probably is, and the raw description."""

    device: str
    kind: str
    description: str


def describe(vid: int | None, pid: int | None, description: str) -> str:
    """What a port probably is, from its USB ids (or its driver's description when it has none)."""
    if vid is not None and pid is not None:
        known = KNOWN_ADAPTERS.get((vid, pid))
        if known:
            return known
        vendor = KNOWN_VENDORS.get(vid)
        if vendor:
            return f"{vendor} USB serial ({vid:04x}:{pid:04x})"
        return f"USB device {vid:04x}:{pid:04x}"
    return "not USB (built-in or virtual serial port)" if description in ("", "n/a") else description


def list_ports() -> list[PortInfo]:
    """Every serial port pyserial finds, sorted by device."""
    from serial.tools import list_ports as lister

    found = []
    for port in sorted(lister.comports(), key=lambda p: p.device):
        description = port.description or ""
        found.append(PortInfo(port.device, describe(port.vid, port.pid, description), description))
    return found


def probe(device: str, timeout_s: float = 0.05) -> str:
    """Which rate ``device`` answers at as an OI robot, or why not, in a few words."""
    from create_vc.driver import Create
    from create_vc.errors import DeviceError

    last = "no answer"
    for baud in PROBE_BAUDS:
        model = (model_at_baud(baud) or Model.CREATE2).value  # 19200: either; the handshake is the same
        try:
            with Create(
                device, model=model, baud=baud, timeout_s=timeout_s, connect_timeout_s=0.3, open_settle_s=0.0
            ) as robot:
                mode = robot.mode()
                rtt = robot.link_latency_s
                rtt_text = f", round trip {rtt * 1000:.1f} ms" if rtt is not None else ""
                guess = {115200: "a Create 2", 57600: "a Create 1", 19200: "a Create left at 19200"}[baud]
                return f"answers at {baud} baud ({guess}; mode {mode.name.capitalize()}{rtt_text})"
        except DeviceError as error:
            text = str(error)
            if "cannot open" in text:
                return text
            last = f"no answer at {', '.join(str(b) for b in PROBE_BAUDS)} baud"
    return last


@app.command()
def ports(
    probe_ports: bool = typer.Option(False, "--probe", help="Open each port and ask for an OI robot."),
    extra: list[str] = typer.Option(  # noqa: B008
        [], "--port", metavar="DEVICE", help="Also show (and probe) this device or pyserial URL; repeatable."
    ),
) -> None:
    """List serial ports and what they probably are; --probe: which answer as a Create, at what baud."""
    found = list_ports()
    listed = {p.device for p in found}
    found += [PortInfo(device, "given with --port", "") for device in extra if device not in listed]
    if not found:
        typer.echo(
            "no serial ports found; plug in the robot's USB cable (on Linux it appears as /dev/ttyUSB0)"
        )
        return
    for info in found:
        line = f"{info.device}  {info.kind}"
        if probe_ports:
            line += f"  -> {probe(info.device)}"
        typer.echo(line)
