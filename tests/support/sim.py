"""Helpers for the simulator tests: open createsim:// ports and talk raw OI bytes to them."""

from __future__ import annotations

import math

import serial

import create_vc  # noqa: F401  (registers the createsim:// handler)
from firmware_protocol import DEFAULT_BAUD, Model


def open_sim(
    model: str = "create2", timeout: float | None = 0.05, baudrate: int | None = None, **params: object
):
    """A lockstep createsim:// port at the model's default baud; extra URL parameters as keywords."""
    query = "&".join(f"{key}={value}" for key, value in {"model": model, **params}.items())
    return serial.serial_for_url(
        f"createsim://?{query}", baudrate=baudrate or DEFAULT_BAUD[Model(model)], timeout=timeout
    )


def read_for(port, seconds: float) -> bytes:
    """Everything the robot sends during the next ``seconds`` of simulated time."""
    old = port.timeout
    port.timeout = seconds
    data = port.read(10_000_000)
    port.timeout = old
    return data


def ask(port, request: bytes, size: int) -> bytes:
    """Flush, send a request, read ``size`` bytes of reply."""
    port.reset_input_buffer()
    port.write(request)
    return port.read(size)


def s16(data: bytes) -> int:
    """Big-endian signed 16-bit."""
    return int.from_bytes(data, "big", signed=True)


def wrap_delta(new: int, old: int) -> int:
    """Difference of two 16-bit counter readings, correct across the wrap."""
    return ((new - old + 32768) & 0xFFFF) - 32768


def heading_error_deg(a_rad: float, b_rad: float) -> float:
    """Smallest angle between two headings, degrees."""
    return abs(math.degrees((a_rad - b_rad + math.pi) % (2 * math.pi) - math.pi))
