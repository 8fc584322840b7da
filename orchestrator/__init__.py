"""foldwing-cosim: coupled CFD / rigid-body co-simulation of orthogonal biaxial folding wings."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("foldwing-cosim")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+source"

__all__ = ["__version__"]
