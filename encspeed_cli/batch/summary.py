"""A sweep's summary: per (dt, k, method) the worst and median error and how many captures
are over their bound, the reference's own error counted in, and why a method is over its
bound nearly everywhere (docs/method.md §4.7)."""

from __future__ import annotations

import statistics

from encspeed_cli.theory.verdict import NOTABLE_SHARE, judge, reference_error

#: A method over its sampled bound on at least this share of a group's captures is
#: explained in numbers.
MOSTLY_OVER = 0.9


def row_verdict(row: dict, records: dict):
    """A row's :class:`~encspeed_cli.theory.verdict.Verdict` against its bounds."""
    D = int(round(row["dt_s"] * row["fs_hz"])) if row.get("fs_hz") else 0
    return judge(row["method"], row["max_abs_rel_error"], row["reference_rev_s"] or 0.0,
                 reference_error(row, records), row["omega_lim_rev_s"], D,
                 row["bound_sampled_rel_error"], row["bound_rel_error"])


def summary(rows: list, records: dict | None = None) -> list[dict]:
    """Per (dt, k, method), in the rows' order: ``captures``, the ``worst`` and the
    ``median`` max |relative error| (None when no capture had an estimate),
    ``over_sampled_bound`` (the captures whose error exceeds their sampled bound, widened by
    the reference's own error: :func:`~encspeed_cli.theory.verdict.judge`), ``over_paper_bound``,
    and ``reference_share``, the largest share of its bound the reference's own error takes
    in the group when it is at least 10 % (else None).

    ``records`` are the captures' records (capture -> its sidecar entry: the reference's
    error); without them every reference counts as exact.
    """
    records = records or {}
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["dt_s"], r["k"], r["method"]), []).append(r)
    out = []
    for (dt, k, method), group in groups.items():
        errs = [r["max_abs_rel_error"] for r in group if r["max_abs_rel_error"] is not None]
        verdicts = [row_verdict(r, records) for r in group]
        shares = [v.share for v in verdicts if v.share is not None]
        share = max(shares, default=None)
        out.append({"dt_s": dt, "k": k, "method": method, "captures": len(group),
                    "worst": max(errs) if errs else None,
                    "median": statistics.median(errs) if errs else None,
                    "over_sampled_bound": _count(v.over_sampled for v in verdicts),
                    "over_paper_bound": _count(v.over_paper for v in verdicts),
                    "reference_share": share if share is not None and share >= NOTABLE_SHARE
                    else None})
    return out


def _count(flags) -> int | None:
    """How many are True; None when none has a verdict (no bound applies: a moving
    reference, or a method without one)."""
    flags = [f for f in flags if f is not None]
    return sum(flags) if flags else None


def why_over(groups: list, records: dict | None = None) -> list[str]:
    """One line per method over its sampled bound on at least 90 % of the captures of some
    (dt, k): where, and the discs' pitch error that explains it (the quality line's, which
    includes eccentricity), from the captures' records."""
    records = records or {}
    mostly: dict = {}
    for g in groups:
        if g["captures"] and (g["over_sampled_bound"] or 0) >= MOSTLY_OVER * g["captures"]:
            mostly.setdefault(g["method"], []).append(g)
    if not mostly:
        return []
    pitches = [r["pitch_error"] for r in records.values() if r and r.get("pitch_error")]
    if pitches:
        rms = sorted({f"{p['rms'] * 100:.2f}" for p in pitches}, key=float)
        peak = max(p["max_abs"] for p in pitches) * 100
        spread = rms[0] if len(rms) == 1 else f"{rms[0]}-{rms[-1]}"
        cause = (f"the bounds assume equal slot pitches at a constant speed, and the discs' "
                 f"pitch error (eccentricity included) is rms {spread} % of a pitch, up to "
                 f"{peak:.2f} %, on the {len(pitches)} of {len(records)} captures with a pitch "
                 f"diagnostic")
    else:
        cause = ("the bounds assume equal pitches at a constant speed, which these captures "
                 "do not show (no pitch diagnostics on these lines)")
    lines = []
    for method, gs in mostly.items():
        where = ", ".join(f"dt {g['dt_s'] * 1e3:g} ms k {g['k']} "
                          f"({g['over_sampled_bound']}/{g['captures']})" for g in gs)
        lines.append(f"{method} is over its sampled bound on at least "
                     f"{MOSTLY_OVER * 100:g} % of the captures at {where}: {cause}")
    return lines
