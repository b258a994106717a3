"""firmware_protocol's package namespace: public names load on first use (issue 17) and mean what
they meant when the package imported every submodule eagerly."""

from __future__ import annotations

import subprocess
import sys

import firmware_protocol
import firmware_protocol.annotate
import firmware_protocol.robot_spec


def test_every_public_name_resolves_to_its_submodules_object() -> None:
    for name in firmware_protocol.__all__:
        value = getattr(firmware_protocol, name)
        if name == "commands":
            assert value is sys.modules["firmware_protocol.commands"]
        else:
            home = sys.modules[f"firmware_protocol.{firmware_protocol._HOME[name]}"]
            assert value is getattr(home, name), name


def test_names_shared_with_submodules_stay_the_functions() -> None:
    # Both submodules were imported above, which binds a module on the package under its name.
    from firmware_protocol import annotate, robot_spec

    assert robot_spec is sys.modules["firmware_protocol.robot_spec"].robot_spec
    assert annotate is sys.modules["firmware_protocol.annotate"].annotate
    assert firmware_protocol.robot_spec is robot_spec and callable(robot_spec)


def test_unknown_name_is_an_attribute_error() -> None:
    try:
        firmware_protocol.no_such_name  # noqa: B018
    except AttributeError as error:
        assert "no_such_name" in str(error)
    else:
        raise AssertionError("expected AttributeError")


def test_importing_the_package_loads_no_submodule() -> None:
    code = ("import sys, firmware_protocol; "
            "print(sorted(m for m in sys.modules if m.startswith('firmware_protocol.')))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    assert out.strip() == "[]"
