"""settings.py: one frozen record, checked once."""

import dataclasses

import pytest

from encspeed_cli.errors import InputError
from encspeed_cli.estimators import METHODS
from encspeed_cli.analysis.settings import Settings


def test_methods_parsed_once_in_order():
    assert Settings(pul=160, dt=1e-3).methods == METHODS
    assert Settings(pul=160, dt=1e-3, methods="mt,period,mt").methods == ("mt", "period")
    assert Settings(pul=160, dt=1e-3, methods=["sync-harmonic"]).methods == ("sync-harmonic",)


def test_frozen_and_replace_checks_again():
    s = Settings(pul=160, dt=1e-3, threshold="auto", min_pulse=None)
    assert s.threshold is None and s.min_pulse == 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.k = 4
    assert s.replace(k=4).k == 4 and s.k == 1
    with pytest.raises(InputError, match="k must be a positive integer"):
        s.replace(k=0)


@pytest.mark.parametrize("changes,match", [
    ({"pul": 0}, "pul must be a positive integer"),
    ({"pul": 1.5}, "pul must be a positive integer"),
    ({"dt": 0}, "dt must be positive"),
    ({"methods": "mt,nope"}, "unknown method nope"),
    ({"edge": "up"}, "unknown edge mode"),
    ({"zero_speed": "lax"}, "zero speed mode"),
    ({"quadrature": "x3"}, "unknown quadrature mode"),
    ({"quadrature": "x4", "step_dir": (0, 1)}, "step_dir= and quadrature= exclude each other"),
    ({"step_dir": (1, 1)}, "step_dir= must be two different channels"),
    ({"reference": -1.0}, "reference= must be mt, track, a file or a positive speed"),
    ({"reference": True}, "reference= must be mt, track, a file or a positive speed"),
    ({"reference_units": "furlongs"}, "reference_units= must be one of"),
])
def test_refusals_name_the_argument(changes, match):
    with pytest.raises(InputError, match=match):
        Settings(**{"pul": 160, "dt": 1e-3, **changes})
