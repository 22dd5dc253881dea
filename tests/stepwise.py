"""Plain sample-by-sample versions of the estimators, written straight from the
definitions of docs/method.md §2.

Slow on purpose: one Python step per sample, no numpy. The fast estimators must agree with
these exactly. ``sync_machine`` also records its state after every event, for the paper's
Fig. 5 and 6.
"""

from __future__ import annotations


def sync_machine(edges, n, D, log=None):
    """The synchronized state machine. Returns [(known_at, Nep, Ndt)] per complete cycle.

    ``log``, if a list, receives (sample, event, Cep, Cdt, Nep, Ndt) after every event.
    """
    pulses = set(int(e) for e in edges)
    Cep = Cdt = Nep = Ndt = 0
    waiting = True
    clock_start = 0
    synced_once = False
    out = []
    for i in range(n):
        pulse = i in pulses
        if pulse and not waiting:
            Cep += 1
            if log is not None:
                log.append((i, "pulse", Cep, Cdt, Nep, Ndt))
        if i - clock_start == D:
            if Cep > 0:
                Nep = Cep
            Cep = 0
            Cdt += 1
            clock_start = i
            waiting = True
            if log is not None:
                log.append((i, "tick", Cep, Cdt, Nep, Ndt))
        if pulse and waiting:
            Ndt = Cdt
            if synced_once:
                out.append((i, Nep, Ndt))
            synced_once = True
            Cdt = 0
            clock_start = i
            waiting = False
            Cep += 1
            if log is not None:
                log.append((i, "sync", Cep, Cdt, Nep, Ndt))
    return out


def sync_speeds(edges, n, D, omega_lim):
    """(time, upper, lower, harmonic) per cycle, from :func:`sync_machine`."""
    rows = []
    for t, nep, ndt in sync_machine(edges, n, D):
        up = nep / ndt * omega_lim
        lo = ((nep - 1) / ndt if nep >= 2 else 1 / (ndt + 1)) * omega_lim
        rows.append((t, up, lo, 2 * up * lo / (up + lo)))
    return rows


def fixed_time(edges, n, D, omega_lim):
    pulses = set(int(e) for e in edges)
    out, count = [], 0
    for i in range(n):
        if i > 0 and i % D == 0:  # the window [i - D, i) closes
            if i > D:
                out.append((i, count * omega_lim))
            count = 0
        if i in pulses:
            count += 1
    return out


def fixed_space(edges, n, D, omega_lim):
    pulses = set(int(e) for e in edges)
    out, ticks, seen = [], 0, False
    for i in range(n):
        if i > 0 and i % D == 0:
            ticks += 1
        if i in pulses:
            if seen and ticks > 0:
                out.append((i, omega_lim / ticks))
            seen, ticks = True, 0
    return out


def s_and_mt(edges, n, D, omega_lim):
    """(s-method rows, mt rows), tick by tick."""
    pulses = sorted(int(e) for e in edges)
    s_rows, mt_rows = [], []
    P_last, tick_last, started = 0, 0, False
    E_prev = None
    p = 0
    i = 1
    while i * D < n:
        while p < len(pulses) and pulses[p] < i * D:
            p += 1
        if p != P_last:
            if started:
                ndt = i - tick_last
                s_rows.append((i * D, (p - P_last) / ndt * omega_lim))
            started = True
            P_last, tick_last = p, i
        E = p - 1
        if E >= 0 and (E_prev is None or E > E_prev):
            if E_prev is not None:
                mt_rows.append((i * D, (E - E_prev) * omega_lim * D / (pulses[E] - pulses[E_prev])))
            E_prev = E
        i += 1
    return s_rows, mt_rows
