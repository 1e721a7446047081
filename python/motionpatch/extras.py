"""Optional Python packages a feature needs, checked before any work starts.

`pip install .` installs every package the CLI uses (pyproject.toml
dependencies); an install made without them (``--no-deps``, a copied
package inside Blender's Python) learns at once which one to add, instead
of crashing after minutes of work."""
from __future__ import annotations

import importlib.util

from . import _core

#: feature module -> the pip package that provides it
PACKAGES = {"matplotlib": "matplotlib>=3.7", "OpenEXR": "OpenEXR>=3.5", "pxr": "usd-core>=24.8",
            "openjd.model": "openjd-cli>=0.8"}
#: feature module -> the optional extra of pyproject.toml that installs it
EXTRAS = {"pxr": "usd", "openjd.model": "farm"}


def require(module: str, feature: str) -> None:
    """Raise MotionPatchError naming `feature` and the pip command when
    `module` cannot be imported."""
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a None entry in sys.modules, or a broken package
        found = False
    if not found:
        package = PACKAGES.get(module, module)
        how = (f"the optional extra motionpatch[{EXTRAS[module]}]" if module in EXTRAS
               else "or reinstall motionpatch without --no-deps")
        raise _core.MotionPatchError(f"{feature} needs the Python package '{module}', which is not installed: "
                                     f"run  python3 -m pip install '{package}'  ({how}), then try again")
