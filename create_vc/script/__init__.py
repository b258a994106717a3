"""The offline way to run a plan on a Create 1: compile it into an OI script (at most 100 bytes), check
it on a firmware model, and upload and verify it over the serial port.

``compiler`` turns a plan file into a script (its concerns split into ``envelope``, ``staircase``,
``layout``, ``firmware``, ``prediction``, ``compile_loop``, ``refit`` and ``refine``); ``upload``
stores, verifies and plays it.
"""

from create_vc.script.compiler import (
    BUMP_NOTE,
    OPEN_LOOP_NOTE,
    SCRIPT_CAPACITY_BYTES,
    CompiledScript,
    FirmwareModel,
    Prediction,
    ScriptOptions,
    Step,
    compile_plan,
    predict,
    refit_plan,
    tick_margins,
)
from create_vc.script.upload import SimOutcome, UploadResult, show_script, simulated_outcome, upload_script

__all__ = [
    "BUMP_NOTE",
    "OPEN_LOOP_NOTE",
    "SCRIPT_CAPACITY_BYTES",
    "CompiledScript",
    "FirmwareModel",
    "Prediction",
    "ScriptOptions",
    "SimOutcome",
    "Step",
    "UploadResult",
    "compile_plan",
    "predict",
    "refit_plan",
    "show_script",
    "simulated_outcome",
    "tick_margins",
    "upload_script",
]
