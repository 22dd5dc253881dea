"""The modes options choose among, in one place (no numpy, so the help can read them).

Edges per encoder slot set the angle between edges and omega_lim = k / (pul e dt)
(docs/method.md §1.3, §1.5, §1.7).
"""

#: Single-channel edge modes and the edges each counts per slot.
EDGE_MODES = {"rising": 1, "falling": 1, "both": 2}
#: Quadrature decoding modes: events per slot, and x4 steps per event.
QUADRATURE_MODES = {"x1": 1, "x2": 2, "x4": 4}
STEPS_PER_EVENT = {"x1": 4, "x2": 2, "x4": 1}
#: Absolute code lines (``--gray``): one event per position step.
GRAY_MODE = "gray"
#: Edges (or quadrature events) per encoder slot, for every mode.
EDGES_PER_PULSE = {**EDGE_MODES, **QUADRATURE_MODES, GRAY_MODE: 1}
#: honest: an estimate decays while no pulse comes (docs/method.md §5); strict: the paper's.
ZERO_SPEED_MODES = ("honest", "strict")
