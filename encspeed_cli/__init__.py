"""encspeed: speed estimation from sampled incremental-encoder captures.

Data flows one way: file -> :class:`~encspeed_cli.capture.records.Capture` -> edges
(:mod:`encspeed_cli.signal.pulses`) -> estimates (:mod:`encspeed_cli.estimators`) -> tables
(:mod:`encspeed_cli.analysis.pipeline`, :mod:`encspeed_cli.report`).

For notebooks, the names below are imported on first use (so the command line stays quick):

>>> import encspeed_cli as enc                                   # doctest: +SKIP
>>> cap = enc.read_capture("sample_data/capture_5V.mat")          # doctest: +SKIP
>>> result = enc.estimate(cap, pul=160, dt=1e-3)                  # doctest: +SKIP
>>> result.table()["max_abs_rel_error"]                           # doctest: +SKIP
"""

__version__ = "0.1.0"

_LAZY = {
    "read_capture": ("encspeed_cli.io", "read_capture"),
    "detect": ("encspeed_cli.signal.pulses", "detect"),
    "Settings": ("encspeed_cli.analysis.pipeline", "Settings"),
    "estimate_capture": ("encspeed_cli.analysis.pipeline", "estimate_capture"),
    "estimate_edges": ("encspeed_cli.estimators.bank", "estimate_edges"),
    "METHODS": ("encspeed_cli.estimators", "METHODS"),
    "paper_bound": ("encspeed_cli.theory.bounds", "paper_bound"),
    "sampled_bound": ("encspeed_cli.theory.bounds", "sampled_bound"),
    "simulate": ("encspeed_cli.sim.simulate", "simulate"),
    "Model": ("encspeed_cli.sim.simulate", "Model"),
}

__all__ = ["estimate", *_LAZY]


def __dir__():
    """The module's names with the lazily loaded ones (``dir(encspeed_cli)`` shows them)."""
    return sorted(set(globals()) | set(_LAZY))


def __getattr__(name):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(module), attr)
    raise AttributeError(f"module 'encspeed_cli' has no attribute {name!r}")


def estimate(capture, pul: int, dt: float, **settings):
    """Read (if given a path) and estimate: the library form of ``encspeed estimate``.

    Parameters
    ----------
    capture : str or Capture
        A path (any readable format; ``fs=`` may be given among ``settings``) or a Capture.
    pul : int
        Pulses per revolution.
    dt : float
        Estimator sampling time, s.
    **settings
        Any :class:`~encspeed_cli.analysis.pipeline.Settings` field (``k``, ``methods``, ``edge``,
        ``reference``, ``subsample``, ...), and ``fs``/``ts`` for a path.

    Returns
    -------
    EstimateResult
        ``.estimates`` (per method: ``time`` samples and ``speed`` rev/s arrays),
        ``.rows`` and ``.table()`` (columns as arrays), ``.as_json()``.
    """
    from encspeed_cli.analysis.pipeline import Settings, estimate_capture
    from encspeed_cli.io import read_capture

    fs, ts = settings.pop("fs", None), settings.pop("ts", None)
    if isinstance(capture, str):
        capture = read_capture(capture, fs=fs, ts=ts)
    return estimate_capture(capture, Settings(pul=pul, dt=dt, **settings))
