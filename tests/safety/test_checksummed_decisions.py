"""Safety decisions come from checksummed data only: Query List replies (no checksum) feed odometry only."""

from __future__ import annotations

import pytest

from create_vc.driver.modes import ModeReader
from firmware_protocol.models import Mode
from tests.executive.test_executive_simruns import mission_paths, run_on_sim

CREATE1 = next(p for p in mission_paths() if "create1" in str(p))


def test_a_lone_unchecksummed_4_does_not_latch_the_plus_one_workaround() -> None:
    reader = ModeReader()
    assert reader.decode(4, checked=False) is None and reader.offset == 0  # one corrupted reply byte
    assert reader.decode(2, checked=False) is Mode.SAFE
    assert reader.decode(4, checked=False) is None and reader.offset == 0
    assert reader.decode(4, checked=False) is Mode.FULL and reader.offset == 1  # two agreeing reads


def test_a_checksummed_4_latches_at_once() -> None:
    reader = ModeReader()
    assert reader.decode(4) is Mode.FULL and reader.offset == 1


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_corrupted_replies_never_fake_a_cliff_bump_or_mode_on_create1(seed: int) -> None:
    """Robot-to-host byte corruption hits Create 1's Query List odometry replies (no checksum) as well as
    the stream frames (checksummed): no run stops for a cliff, bump, drop or mode it did not have."""
    run = run_on_sim(CREATE1, "corrupt_rate=0.002", seed=seed)
    assert run.result.stop_code not in ("cliff", "bump", "wheel_drop", "mode"), run.result.reason
    assert run.create.mode_offset == 0
    assert run.create.odometry_reads > 0
