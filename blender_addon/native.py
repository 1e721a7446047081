"""Whether the motionpatch native module loads, and saying so when it does not.

The add-on registers without it (every panel and operator is pure Python);
everything that computes needs `motionpatch._core`, the compiled part built
for one platform and one Python (the extension's wheel). When it cannot load
(wrong platform, a Blender whose Python differs from the wheel's, a broken
install), every panel draws one clear box instead of its contents and the
operators that need it are greyed out with the same reason, instead of
raising a traceback at the first click.

A failed import is remembered (trying again re-runs the package's
__init__ up to the failing import, ~6 ms, and panels and polls ask many
times per redraw) until `retry()` or until the add-on is enabled again,
which Blender does when the extension is reinstalled.
"""
from __future__ import annotations

import importlib
import sys
import textwrap

#: The compiled module every computing operator needs.
MODULE = "motionpatch._core"


#: The reason of the failed import, once it failed (see the module doc).
_failure: dict = {}


def load_error() -> str | None:
    """None when the native module loads, else the reason it does not."""
    if "reason" in _failure:
        return _failure["reason"]
    try:
        importlib.import_module(MODULE)
    except Exception as e:  # ImportError, or a failing module initialiser
        _failure["reason"] = f"{type(e).__name__}: {e}"
        return _failure["reason"]
    return None


def retry() -> None:
    """Forget a failed import: the next `load_error` imports again."""
    _failure.clear()


def message(reason: str) -> str:
    """What to tell the user: what failed, why, and what to do."""
    import bpy
    py = f"{sys.version_info.major}.{sys.version_info.minor}"
    return (f"MotionPatch's native module could not load ({reason}). Reinstall the Motion Patches extension "
            f"built for this platform and Blender {bpy.app.version_string} (Python {py}); see the README, "
            f"'When the native module fails to load'.")


def draw_failure(layout) -> bool:
    """Draw the failure box in a panel's layout; True when drawn (the panel
    then draws nothing else)."""
    reason = load_error()
    if reason is None:
        return False
    box = layout.box()
    box.alert = True
    lines = textwrap.wrap(message(reason), width=44)
    box.label(text=lines[0], icon='ERROR')
    for line in lines[1:]:
        box.label(text=line)
    return True


class NeedsNative:
    """Mix-in for operators that need the native module: greyed out, with
    the reason as the tooltip, while it cannot load."""

    @classmethod
    def poll(cls, context):
        reason = load_error()
        if reason is None:
            return True
        cls.poll_message_set(message(reason))
        return False
