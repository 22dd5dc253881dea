"""pulses.py: decimation and the choice of channel (the scan itself is tested through
test_comparator.py, test_subsample.py and test_streaming.py)."""

import numpy as np
import pytest

from encspeed_cli.capture.records import Capture, Channel
from encspeed_cli.errors import InputError
from captures import square
from encspeed_cli.signal.pulses import choose_channel
from oneshot import decimate


def test_decimate():
    e = np.arange(10)
    assert decimate(e, 3).tolist() == [0, 3, 6, 9]
    with pytest.raises(InputError):
        decimate(e, 0)


def test_choose_most_pulse_like_channel():
    rng = np.random.default_rng(0)
    ramp = Channel("ramp", np.linspace(0, 1, 2000))
    noise = Channel("noise", rng.normal(0, 1, 2000))
    enc = Channel("enc", square())
    cap = Capture("f", [ramp, noise, enc], fs=1000.0)
    assert choose_channel(cap).name == "enc"
    assert choose_channel(cap, "noise").name == "noise"
    assert choose_channel(cap, "0").name == "ramp"
    with pytest.raises(InputError, match="no channel 'z'"):
        choose_channel(cap, "z")
