"""The SUMO API the open Bridge drives: libsumo in this process, or traci talking to a sumo-gui
process (``--gui``). Both offer the same functions; every call in this package goes through
:data:`sumo`, so that one switch moves them all."""

from __future__ import annotations

from typing import Any

import libsumo

#: libsumo, or the traci module while a GUI Bridge is open.
sumo: Any = libsumo
#: The exceptions the selected API raises for SUMO's refusals.
ERRORS: tuple[type[BaseException], ...] = (libsumo.TraCIException, libsumo.FatalTraCIError)


def select(gui: bool) -> None:
    """Selects traci (for sumo-gui) or libsumo for every later call."""
    global sumo, ERRORS
    if gui:
        import traci
        sumo = traci
        ERRORS = (traci.TraCIException, traci.FatalTraCIError)
    else:
        sumo = libsumo
        ERRORS = (libsumo.TraCIException, libsumo.FatalTraCIError)
