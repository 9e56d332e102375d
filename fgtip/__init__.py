"""fgtip: non-prehensile estimation of m, z_c, x_c and mu_t by push and press-and-pull tipping.

The package's layers and what each holds: docs/design.md ("Layers")."""
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("fgtip")
except PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "0+unknown"
