"""Whether a measured error is over its bound, the reference's own error counted in.

A row's error is measured against a reference whose own relative error is up to ``eps``
(:attr:`~encspeed_cli.reference.choice.Reference.error_rel`). The true speed is then anywhere in
``reference / (1 + eps) .. reference / (1 - eps)``, and an estimate whose true error is ``e``
reads an error of at most ``(|e| + eps) / (1 - eps)`` against the reference. So a row is
over its bound when its error exceeds that, with ``e`` the worst bound over those speeds
(docs/method.md §4.7). With ``eps = 0`` this is the plain comparison with the bound at the
reference speed.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from encspeed_cli.theory.bounds import paper_bound, sampled_bound, segment_edges

#: A measured error over its bound by less than this fraction of it, or by less than
#: ``ABSOLUTE``, is rounding (an exactly periodic train's errors are 1e-16, not 0).
ROUNDING = 1e-9
ABSOLUTE = 1e-12
#: The reference's own error is worth saying where it is at least this share of a bound.
NOTABLE_SHARE = 0.10


@dataclass(frozen=True)
class Verdict:
    """One row against its bounds.

    Attributes
    ----------
    over_sampled, over_paper : bool or None
        The error exceeds the sampled (or paper) bound, widened by the reference's error;
        None where there is no such bound or no error.
    share : float or None
        The reference's own error over the sampled bound it checks (or the paper's where
        there is no sampled one).
    """

    over_sampled: bool | None
    over_paper: bool | None
    share: float | None


@lru_cache(maxsize=65536)
def worst_near(method: str, speed: float, eps: float, omega_lim: float,
               D: int) -> tuple[float | None, float | None]:
    """The worst paper and sampled bound of ``method`` over the speeds a reference of
    ``speed`` (rev/s) with relative error ``eps`` allows.

    The paper's bound is piecewise constant: its worst is at an end of the range or just
    below a segment edge inside it, all of which are tried. The sampled bound is taken at 17
    speeds spread over the range and, below every segment edge inside it, the band of
    relative width ``1.5 / D`` where it can exceed the paper's bound.
    """
    if eps <= 0:
        return paper_bound(method, speed, omega_lim), sampled_bound(method, speed, omega_lim, D)
    lo, hi = speed / (1 + eps), speed / (1 - eps)
    edges = segment_edges(lo, hi, omega_lim)
    paper_at = [lo, hi] + [e * (1 - 1e-12) for e in edges] + edges
    sampled_at = [lo + (hi - lo) * j / 16 for j in range(17)]
    for edge in edges:
        sampled_at += [edge * (1 - j / (8 * D)) for j in range(13)]
    worst = lambda xs: max((x for x in xs if x is not None), default=None)  # noqa: E731
    return (worst(paper_bound(method, w, omega_lim) for w in paper_at if lo <= w <= hi),
            worst(sampled_bound(method, w, omega_lim, D) for w in sampled_at if lo <= w <= hi))


def widened(bound: float | None, eps: float) -> float | None:
    """The largest error a method within ``bound`` can read against a reference within
    ``eps``."""
    return None if bound is None else (bound + eps) / (1 - eps)


def judge(method: str, error: float | None, speed: float, eps: float, omega_lim: float,
          D: int, sampled: float | None, paper: float | None) -> Verdict:
    """A row's :class:`Verdict`.

    Parameters
    ----------
    method : str
    error : float or None
        Its max |relative error| against the reference.
    speed : float
        The reference speed, rev/s (its sign aside).
    eps : float
        The reference's own relative error.
    omega_lim : float
        rev/s.
    D : int
        dt in samples.
    sampled, paper : float or None
        The row's bounds at the reference speed (None where none applies: a moving
        reference, or a method without one).
    """
    checked = sampled if sampled is not None else paper
    share = eps / checked if checked and checked > ABSOLUTE else None  # not a rounding 0
    if error is None or (sampled is None and paper is None):
        return Verdict(None, None, share)

    def over(bound, which):
        if bound is None:
            return None
        if error <= bound * (1 + ROUNDING) + ABSOLUTE:  # within the bound at its speed
            return False
        if eps <= 0:
            return True
        near = worst_near(method, abs(speed), eps, omega_lim, D)[which]
        return error > widened(bound if near is None else max(near, bound), eps) * (
            1 + ROUNDING) + ABSOLUTE

    return Verdict(over(sampled, 1), over(paper, 0), share)


def reference_error(row: dict, records: dict) -> float:
    """The own relative error of a row's reference, from its capture's record (0 where the
    record does not say)."""
    record = records.get(row["capture"]) or {}
    errors = record.get("reference_rel_error") or {}
    segment = row.get("segment")
    return float(errors.get("" if segment is None else str(segment), 0.0) or 0.0)
