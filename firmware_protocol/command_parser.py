"""Incremental splitter of a host's byte stream into OI commands, as the robot's firmware reads it.

Like the firmware, it waits for a short command's missing data bytes across reads, so one short
command swallows the bytes after it. A byte that is not an opcode of the model is reported as
``UnknownOpcode`` and skipped (the specs do not say what the robot does; skipping is the assumption).
"""

from __future__ import annotations

from dataclasses import dataclass

from firmware_protocol.models import Model, as_model
from firmware_protocol.opcodes import command_data_length, opcode_table


@dataclass(frozen=True)
class Command:
    """One complete command: its opcode and data bytes."""

    opcode: int
    data: bytes

    @property
    def raw(self) -> bytes:
        """The command as sent on the wire."""
        return bytes([self.opcode]) + self.data


@dataclass(frozen=True)
class UnknownOpcode:
    """A byte read where an opcode was expected that the model does not know."""

    byte: int


class CommandParser:
    """Splits bytes into commands for one model; feed it in any chunking."""

    def __init__(self, model: Model | str) -> None:
        self.model = as_model(model)
        self._opcodes = opcode_table(self.model)
        self._pending = bytearray()
        self._need: int | None = None  # data bytes of the pending command, None while unknown
        self.unknown_count = 0

    @property
    def pending(self) -> bytes:
        """Bytes of the incomplete command held (opcode included), empty when between commands."""
        return bytes(self._pending)

    def reset(self) -> None:
        """Drop any incomplete command (the unknown count is kept)."""
        self._pending.clear()
        self._need = None

    def feed(self, data: bytes) -> list[Command | UnknownOpcode]:
        """Consume bytes; return every command completed by them, in order."""
        out: list[Command | UnknownOpcode] = []
        pending = self._pending
        i, end = 0, len(data)
        while i < end:
            if not pending:
                byte = data[i]
                i += 1
                if byte not in self._opcodes:
                    self.unknown_count += 1
                    out.append(UnknownOpcode(byte))
                    continue
                pending.append(byte)
                self._need = command_data_length(self.model, byte, b"")
            else:
                if self._need is None:
                    # Variable length: take one byte at a time until the length is known.
                    pending.append(data[i])
                    i += 1
                    self._need = command_data_length(self.model, pending[0], bytes(pending[1:]))
                else:
                    take = min(self._need - (len(pending) - 1), end - i)
                    pending += data[i : i + take]
                    i += take
            if self._need is not None and len(pending) - 1 >= self._need:
                out.append(Command(pending[0], bytes(pending[1:])))
                pending.clear()
                self._need = None
        return out
