"""`create-vc decode`: placeholder, replaced by the protocol layer's frame decoder."""

from __future__ import annotations

from create_vc.cli.app import app


@app.command()
def decode() -> None:
    """Decode OI stream bytes (arrives with the protocol layer)."""
