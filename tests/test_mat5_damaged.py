"""A MAT v5 compressed variable whose zlib stream is damaged or cut is one error line."""

import pytest

from encspeed_cli.sim import simulate as sim
from encspeed_cli.capture.columns import chunks
from encspeed_cli.errors import InputError
from encspeed_cli.io import read_capture


def test_a_damaged_or_cut_stream_is_one_error(tmp_path):
    path = tmp_path / "c.mat"
    sim.write(str(path), sim.Model(profile="constant:9", duration_s=2.0, seed=4))
    data = bytearray(path.read_bytes())
    damaged, cut = tmp_path / "damaged.mat", tmp_path / "cut.mat"
    assert data[136:138] == b"\x78\x9c"  # the zlib stream of the compressed element
    data[138:142] = b"\xff" * 4  # its first block: of the reserved type 3, invalid
    damaged.write_bytes(bytes(data))
    data[138:142] = path.read_bytes()[138:142]
    cut.write_bytes(bytes(data[: len(data) * 3 // 4]))
    for bad in (damaged, cut):
        with pytest.raises(InputError) as caught:
            for c in read_capture(str(bad)).channels:  # a lazy trace fails where it is read
                for _ in chunks(c.raw):
                    pass
        assert str(bad) in str(caught.value)
