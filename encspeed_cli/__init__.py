"""encspeed: speed estimation from sampled incremental-encoder captures.

Data flows one way: file -> :class:`~encspeed_cli.capture.Capture` -> edges
(:mod:`encspeed_cli.pulses`) -> estimates (:mod:`encspeed_cli.estimators`) -> tables
(:mod:`encspeed_cli.analysis`, :mod:`encspeed_cli.report`).
"""

__version__ = "0.1.0"
