"""Every speed estimator (docs/method.md §2) behind one table, :data:`TABLE`, and one
interface, :class:`~encspeed_cli.estimators.bank.Bank`.

Each estimator family is a streaming state machine over edge sample indices
(:mod:`~encspeed_cli.estimators.base`); a Bank feeds the families the asked methods need,
keeps each method's statistics and, if asked, every estimate. :data:`TABLE` is the one
table of methods: everything else (the Bank, the bounds, honest zero speed, the command
line's help) reads it. A new estimator is one new module (its family and its two bound
functions) and one row here. The rows name their code by module and attribute, imported on
first use, so reading the table (``encspeed --help``) costs no numpy import.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from encspeed_cli.errors import InputError


@dataclass(frozen=True)
class Method:
    """One row of the method table.

    Attributes
    ----------
    name : str
    module : str
        The module (under ``encspeed_cli.estimators``) holding the three below.
    family_name : str
        The streaming state machine that makes this method's estimates (with others of its
        family): ``family(D, omega_lim).feed(edges, upto, fine)`` returns ``{name: [parts]}``.
    paper_name : str
        ``(high, n) -> float or None``: the paper's worst relative error over segment ``n``
        (``high``: above omega_lim), None where the paper gives none.
    sampled_name : str
        ``(r, P, D) -> list of float``: the relative errors the method can make at ``r`` limit
        speeds, ``P`` samples per pulse and ``D`` samples per dt (docs/method.md §3).
    decays : bool
        Whether honest zero speed adds decay estimates to it (fixed-time reports 0 by itself).
    """

    name: str
    module: str
    family_name: str
    paper_name: str
    sampled_name: str
    decays: bool = True

    def _get(self, attr: str):
        return getattr(importlib.import_module(f"encspeed_cli.estimators.{self.module}"), attr)

    @property
    def family(self) -> type:
        return self._get(self.family_name)

    @property
    def paper_bound(self):
        return self._get(self.paper_name)

    @property
    def sampled_errors(self):
        return self._get(self.sampled_name)


#: The method table, in the order tables show the methods.
TABLE = (
    Method("fixed-time", "counting", "FixedTime", "fixed_time_paper", "fixed_time_errors",
           decays=False),
    Method("fixed-space", "counting", "Intervals", "fixed_space_paper", "fixed_space_errors"),
    Method("period", "counting", "Intervals", "no_paper_bound", "period_errors"),
    Method("sync-upper", "sync", "Sync", "sync_upper_paper", "sync_upper_errors"),
    Method("sync-lower", "sync", "Sync", "sync_lower_paper", "sync_lower_errors"),
    Method("sync-harmonic", "sync", "Sync", "sync_harmonic_paper", "sync_harmonic_errors"),
    Method("s-method", "counting", "ChangeTicks", "no_paper_bound", "s_method_errors"),
    Method("mt", "counting", "ChangeTicks", "no_paper_bound", "mt_errors"),
)
#: Method names in table order.
METHODS = tuple(m.name for m in TABLE)
_BY_NAME = {m.name: m for m in TABLE}


def method(name: str) -> Method:
    """The table row of ``name``.

    Raises
    ------
    InputError
        For a name not in the table.
    """
    try:
        return _BY_NAME[name]
    except KeyError:
        raise InputError(f"unknown method {name!r}: use all or any of "
                         f"{', '.join(METHODS)}") from None


def parse_methods(methods) -> list[str]:
    """``"all"``, a comma list of method names, or a sequence of names: checked, in the
    order given, without repeats."""
    if isinstance(methods, str):
        if methods.strip() == "all":
            return list(METHODS)
        names = [p.strip() for p in methods.split(",") if p.strip()]
    else:
        names = list(methods)
    unknown = [p for p in names if p not in _BY_NAME]
    if unknown or not names:
        raise InputError(f"unknown method {', '.join(unknown) or repr(methods)}: use all or "
                         f"any of {', '.join(METHODS)}")
    return list(dict.fromkeys(names))


_LAZY = {"Bank": "bank", "estimate_edges": "bank", "Estimates": "base"}


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f"encspeed_cli.estimators.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'encspeed_cli.estimators' has no attribute {name!r}")


__all__ = ["METHODS", "TABLE", "Bank", "Estimates", "Method", "estimate_edges", "method",
           "parse_methods"]
