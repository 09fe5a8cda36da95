"""woz_app: a Wizard-of-Oz desk for experiments with an interactive virtual character.

The package is layered (see ``docs/architecture.md``): ``motion`` is the functional model of
animation, ``character`` loads and deforms characters, ``behaviour``/``lipsync``/``session``/
``control`` are the pure experiment logic, ``render``/``audio``/``devices`` talk to hardware and
``gui`` is the PySide6 desk.  ``app`` wires everything together and ``cli`` is the ``woz-app``
command.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
