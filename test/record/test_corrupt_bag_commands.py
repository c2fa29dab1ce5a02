"""A bag whose bytes changed is refused by every command that reads it: one line that names the file
and the chunk, a non-zero exit, and the bag left as it was."""

import pytest
from bagdata import write_run

from npc_ga.cli import main
from npc_ga.record import BagReader, BagWriter, mcap_io


@pytest.fixture
def corrupt_bag(tmp_path):
    """Return (bag, offset of its corrupt chunk): 200 flipped bytes inside the chunk of generation 2."""
    path = tmp_path / "bag"
    with BagWriter(path) as w:
        write_run(w, 4, population=3, genes=30)
    with BagReader(path) as r:
        window = r._window[2]
    file = next(path.glob("*.mcap"))
    with open(file, "rb") as bio:
        scan = mcap_io.scan(bio)
    target = next(c for c in scan.chunks if c.start_time >= window[0] and c.index and len(c.index) > 1)
    data = bytearray(file.read_bytes())
    middle = target.data_offset + target.compressed_size // 2
    data[middle : middle + 200] = bytes(b ^ 0xFF for b in data[middle : middle + 200])
    file.write_bytes(bytes(data))
    return path, target.offset


@pytest.mark.parametrize(
    "argv",
    [
        ["report"],
        ["repair"],
        ["audit"],
        ["export", "--best", "-o", "{tmp}/best.json"],
        ["export", "--generation", "0", "--individual", "0", "-o", "{tmp}/first.json"],
        ["gait", "--best"],
        ["render", "--best", "-o", "{tmp}/walk.png"],
        ["export-motion", "--best", "-o", "{tmp}/walk.bvh"],
        ["replay", "--fast"],
        ["select"],
    ],
)
def test_every_command_refuses_a_corrupt_bag_naming_its_chunk(corrupt_bag, tmp_path, capsys, argv):
    path, offset = corrupt_bag
    before = {p.name: p.read_bytes() for p in path.iterdir()}
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code = main([argv[0], str(path), *argv[1:]])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0
    assert len(err) == 1, err  # one line: no "publishing ..." before it, no stack trace
    assert str(next(path.glob("*.mcap"))) in err[0]
    assert f"chunk at byte {offset} fails its CRC-32 check" in err[0]
    assert {p.name: p.read_bytes() for p in path.iterdir()} == before
    assert not list(tmp_path.glob("best.json")) and not list(tmp_path.glob("walk.*"))
