"""The law registry: the control laws a scenario, a flight, a campaign and a report name.

One entry per law, in the order the laws are drawn and tabulated: the tr_params ``law`` and
``alloc`` it flies (runtime/params.py; alloc None keeps the scenario's controller.alloc), its
legend label (the law and the paper's equation) and its one colour and line style on every
figure (the reference is black dashed, so no law uses plain black or "--").
"""
from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Law", "LAWS", "LAW_LABEL", "LAW_STYLE"]


@dataclass(frozen=True)
class Law:
    """One control law: what the controller flies and how figures show it."""

    name: str
    tr_law: str                  # tr_params law: "mrac" (46) | "emod" (47) | "none"
    alloc: str | None            # tr_params alloc it forces, or None for the scenario's controller.alloc
    label: str                   # legend name
    style: dict = field(default_factory=dict)   # matplotlib color and linestyle


#: Law name -> Law, in drawing order (crmrac, emod, pd, locked).
LAWS = {law.name: law for law in (
    Law("crmrac", "mrac", None, "crmrac (46)", {"color": "tab:blue", "linestyle": "-"}),
    Law("emod", "emod", None, "emod (47)", {"color": "tab:red", "linestyle": "-."}),
    Law("pd", "none", None, "pd (no adaptation)", {"color": "tab:green", "linestyle": (0, (5, 1))}),
    Law("locked", "mrac", "locked", "locked (alpha = 0)", {"color": "tab:purple", "linestyle": (0, (1, 1))}),
)}

#: Legend name of each law (LAWS' labels).
LAW_LABEL = {name: law.label for name, law in LAWS.items()}
#: Line style of each law (LAWS' styles), for ``ax.plot(..., **LAW_STYLE[name])``.
LAW_STYLE = {name: law.style for name, law in LAWS.items()}
