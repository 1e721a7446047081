"""Sub-commands of the `motionpatch` CLI, one module each (see cli.py)."""
