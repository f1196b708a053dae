"""A trial's phi values by name: one name per window, as the CSV, the CLI and the JSON's docs say them.

phi is always the raw Determinants-of-Gait score (``dogbo_sim.dog``), and each value is scored over a named
window. ``phi_sim`` (the grid's simulation of the point, over the grid's window) and ``phi_hw_comparable`` (the
robot's log cut to that window) compare with each other. ``preview_phi`` (the preview's simulation) and
``phi_hw`` (the robot's log) cover the whole trial: a longer run scores higher, so they compare only with each
other. Printing the preview's whole-trial phi as phi_sim made a 30 s preview read 249 beside a grid's 45.
"""

from __future__ import annotations

from typing import Any

PHI_NAMES: dict[str, str] = {
    "phi_sim": "the grid's simulation of the point, over the grid's window",
    "phi_hw_comparable": "the robot's log over the grid's window: compares with phi_sim",
    "preview_phi": "the preview's simulation, over the whole trial",
    "phi_hw": "the robot's log, over the whole trial: compares with preview_phi",
}


def phis(proposal: dict[str, Any] | None, preview: dict[str, Any] | None, phi_hw: float | None,
         phi_hw_comparable: float | None) -> dict[str, float | None]:
    """Each of ``PHI_NAMES``' values of a trial (None where it is not known)."""
    return {"phi_sim": (proposal or {}).get("phi_sim"), "phi_hw_comparable": phi_hw_comparable,
            "preview_phi": (preview or {}).get("phi"), "phi_hw": phi_hw}
