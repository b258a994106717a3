"""create-vc: vc-method planning and a safe executive for the iRobot Create."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("create-vc")
except PackageNotFoundError:  # running from a source tree without an install
    __version__ = "0.0.0+unknown"
