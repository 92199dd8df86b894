"""The installed package's version (a leaf: anything may import it)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("pantosim")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0+unknown"
