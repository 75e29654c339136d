"""The cbm-brain file: the example reads, writes back byte for byte and round-trips; every
kind of invalid brain is refused as a whole, before anything runs, with one line naming
the module and the connection; the readers' refusals (format, version, size, FIFOs,
duplicate keys); the external inputs' drives."""

import copy
import json
import os

import numpy as np
import pytest

import machine.brain as brain_mod
from machine import Chromosome
from machine.brain import Brain, DriveMode
from machine.errors import CbmError, ChromosomeError, ConfigError, FileFormatError, InputError
from repo_paths import BRAINS

EXAMPLE = BRAINS / "loop3.json"


@pytest.fixture(scope="module")
def example():
    return json.loads(EXAMPLE.read_text())


def test_the_example_reads():
    b = Brain.load(EXAMPLE)
    assert b.module_names == ("left", "right", "hub")
    assert b.steps == 8 and b.input_names == ("light",) and b.output_names == ("motor", "probe")
    assert b.modules[2].chromosome == "loop3-hub.json" and b.modules[0].chromosome is None
    c = b.connections[1]                  # hub.out -> right input [0, 1, 2] = input 0, clamp
    assert (c.source, c.channel, c.target, c.input, c.mode) == (2, 0, 1, 0, DriveMode.CLAMP)
    assert b.channel_offsets == (0, 1, 2) and b.output_channels.tolist() == [1, 2]
    assert not b.modules[0].segments.flags.writeable


def test_save_writes_the_same_bytes_and_round_trips(tmp_path):
    b = Brain.load(EXAMPLE)
    os.link(BRAINS / "loop3-hub.json", tmp_path / "loop3-hub.json")
    b.save(tmp_path / "loop3.json")
    assert (tmp_path / "loop3.json").read_bytes() == EXAMPLE.read_bytes()
    b.save(tmp_path / "inline.json", inline=True)
    again = Brain.load(tmp_path / "inline.json")
    assert again == b and again.modules[2].chromosome is None
    assert Brain.from_dict(b.to_dict(), base=BRAINS) == b


def _refused(d, error, *words, base=BRAINS):
    with pytest.raises(error) as e:
        Brain.from_dict(d, base=base, source="b.json")
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("b.json: "), msg
    for w in words:
        assert w in msg, (w, msg)
    return msg


def _set(d, path, value):
    d = copy.deepcopy(d)
    *head, last = path
    node = d
    for k in head:
        node = node[k]
    if value is _DEL:
        del node[last]
    else:
        node[last] = value
    return d


_DEL = object()
C0 = ("connections", 0)

#: (change, error class, words the message must hold)
CASES = {
    "unknown module": ((*C0, "from", "module"), "nope", ConfigError,
                       ["connections[0] (nope.out -> hub input 0)", "unknown module 'nope'"]),
    "unknown destination": ((*C0, "to", "module"), "nope", ConfigError, ["connections[0]", "unknown module 'nope'"]),
    "missing channel": ((*C0, "from", "channel"), "left", ConfigError,
                        ["connections[0] (left.left -> hub input 0)", "module 'left' has no channel 'left'", "out"]),
    "input index": ((*C0, "to", "input"), 2, ConfigError, ["connections[0]", "module 'hub' has no input 2", "2 input cells"]),
    "input outside the box": ((*C0, "to", "input"), [6, 0, 0], ConfigError,
                              ["connections[0]", "cell (6, 0, 0) is outside the 6x6x6 box of module 'hub'"]),
    "not an input cell": ((*C0, "to", "input"), [1, 1, 1], ConfigError,
                          ["connections[0]", "(1, 1, 1) is not an input cell of module 'hub'", "(0, 0, 2)"]),
    "input of the wrong type": ((*C0, "to", "input"), "0", FileFormatError, ["connections[0]", "'input' must be"]),
    "two sources": ((*C0, "to", "input"), 1, ConfigError,
                    ["input 1 (4, 4, 2) of module 'hub' has two sources", "connections[0]", "connections[2]"]),
    "an input and a connection": (("inputs", 0, "to", 0), {"module": "left", "input": 1}, ConfigError,
                                  ["input 1 (3, 2, 1) of module 'left' has two sources", "connections[3]",
                                   "external input 'light'"]),
    "mode": ((*C0, "mode"), "loud", ConfigError, ["connections[0]", "mode must be one of spike, clamp"]),
    "level": ((*C0, "level"), 16, ConfigError, ["connections[0]", "level must be an integer in 0..15"]),
    "level a bool": ((*C0, "level"), True, ConfigError, ["connections[0]", "level"]),
    "connection field": ((*C0, "weight"), 2, FileFormatError, ["connections[0]", "unknown field 'weight'"]),
    "duplicate module": (("modules", 1, "name"), "left", ConfigError, ["two modules are named 'left'"]),
    "bad module name": (("modules", 1, "name"), "a b", ConfigError, ["modules[1]", "'a b' is not a name"]),
    "duplicate output": (("outputs", 1, "name"), "motor", ConfigError, ["two external outputs are named 'motor'"]),
    "output channel": (("outputs", 0, "from", "channel"), "x", ConfigError,
                       ["external output 'motor'", "module 'right' has no channel 'x'"]),
    "input cell outside": (("modules", 0, "input_cells", 1), [4, 0, 0], ConfigError,
                           ["module 'left'", "input_cells[1] (4, 0, 0) is outside the 4x4x4 box"]),
    "input cells not a list": (("modules", 0, "input_cells"), 5, FileFormatError, ["module 'left'", "'input_cells' must be a list"]),
    "size": (("modules", 0, "size"), [4, 4], ConfigError, ["module 'left'", "size"]),
    "preset": (("modules", 0, "preset"), "codi-2", ConfigError, ["module 'left'", "unknown preset 'codi-2'"]),
    "drive_max": (("modules", 0, "drive_max"), -1, ConfigError, ["module 'left'", "drive_max"]),
    "module field": (("modules", 0, "colour"), "red", FileFormatError, ["module 'left'", "unknown field 'colour'"]),
    "inline chromosome length": (("modules", 0, "chromosome", "segments"), [0] * 27, ChromosomeError,
                                 ["module 'left'", "27 segments but the 4x4x4 box has 64 cells"]),
    "inline chromosome values": (("modules", 0, "chromosome", "segments"), [0] * 63 + [1 << 7], ChromosomeError,
                                 ["module 'left'", "segment 63", "7 bits"]),
    "chromosome size": (("modules", 0, "chromosome"), "loop3-hub.json", ChromosomeError,
                        ["module 'left'", "loop3-hub.json", "6x6x6 box but the configuration size is 4x4x4"]),
    "chromosome missing": (("modules", 0, "chromosome"), "nowhere.json", FileFormatError,
                           ["module 'left'", "nowhere.json does not exist"]),
    "chromosome type": (("modules", 0, "chromosome"), 3, FileFormatError, ["module 'left'", "'chromosome' must be"]),
    "no chromosome": (("modules", 0, "chromosome"), _DEL, FileFormatError, ["module 'left' lacks 'chromosome'"]),
    "steps": (("steps",), "8", ConfigError, ["'steps' must be an integer"]),
    "steps zero": (("steps",), 0, ConfigError, ["'steps' must be an integer in 1..65536"]),
    "no steps": (("steps",), _DEL, FileFormatError, ["lacks 'steps'"]),
    "modules": (("modules",), {}, FileFormatError, ["'modules' must be a list"]),
    "no modules": (("modules",), [], ConfigError, ["'modules' is empty"]),
    "field": (("wires",), [], FileFormatError, ["unknown field 'wires'"]),
    "format": (("format",), "cbm-chromosome", FileFormatError, ["not a brain file"]),
    "newer version": (("version",), 2, FileFormatError, ["version 2", "newer", "reads version 1"]),
    "external input empty": (("inputs", 0, "to"), [], FileFormatError, ["external input 'light'", "non-empty"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_an_invalid_brain_is_refused_in_one_line(example, case):
    path, value, error, words = CASES[case]
    _refused(_set(example, path, value), error, *words)


def test_two_channels_of_one_name(example):
    d = _set(example, ("modules", 0, "channels"), [[[0, 0, 0]], [[1, 0, 0]]])
    _refused(_set(d, ("modules", 0, "channel_names"), ["out", "out"]), ConfigError,
             "module 'left': two channels are named 'out'")


def test_errors_are_the_toolkits_bad_input_errors():
    for _, _, error, _ in CASES.values():
        assert issubclass(error, CbmError) and issubclass(error, ValueError)


def test_the_file_readers_refuse(tmp_path, example, monkeypatch):
    p = tmp_path / "b.json"
    p.write_text(EXAMPLE.read_text().replace('"steps": 8,', '"steps": 8, "steps": 9,'))
    with pytest.raises(FileFormatError, match="key \"steps\" appears twice"):
        Brain.load(p)
    p.write_text("{not json")
    with pytest.raises(FileFormatError, match="not a JSON file"):
        Brain.load(p)
    p.write_text(json.dumps(example))
    monkeypatch.setattr(brain_mod, "BRAIN_JSON_BYTES", 100)
    with pytest.raises(FileFormatError, match="more than a brain file can be"):
        Brain.load(p)
    monkeypatch.undo()
    with pytest.raises(FileFormatError, match="does not exist"):
        Brain.load(tmp_path / "none.json")
    if hasattr(os, "mkfifo"):
        os.mkfifo(tmp_path / "fifo.json")
        with pytest.raises(FileFormatError, match="named pipe"):
            Brain.load(tmp_path / "fifo.json")
    # a chromosome file named relative to the brain file's folder, not the current one
    os.link(BRAINS / "loop3-hub.json", tmp_path / "loop3-hub.json")
    assert Brain.load(p) == Brain.load(EXAMPLE)


def test_a_chromosome_file_of_another_preset(tmp_path, example):
    Chromosome(np.zeros(216, np.uint16), (6, 6, 6), "cho-song").save(tmp_path / "hub.json")
    _refused(_set(example, ("modules", 2, "chromosome"), "hub.json"), ChromosomeError,
             "module 'hub'", "hub.json", "preset 'cho-song'", base=tmp_path)


def test_the_constructor_checks_the_whole_again():
    b = Brain.load(EXAMPLE)
    c = b.connections[0]
    with pytest.raises(ConfigError, match="has two sources"):
        Brain(b.modules, b.connections + (c,), b.inputs, b.outputs, b.steps)
    with pytest.raises(ConfigError, match="no channel 5"):
        Brain(b.modules, [type(c)(0, 5, 2, 0)], b.inputs, b.outputs, b.steps)


# --- external inputs ----------------------------------------------------------------------------

def test_external_input_drives():
    b = Brain.load(EXAMPLE)
    assert b.check_inputs(None, 3).tolist() == [[0], [0], [0]]
    assert b.check_inputs({"light": 4}, 2).tolist() == [[4], [4]]
    assert b.check_inputs({"light": [1, 2, 3, 9]}, 3).tolist() == [[1], [2], [3]]
    assert b.check_inputs(np.array([[1], [2]]), 2).tolist() == [[1], [2]]
    for bad, words in (({"dark": 1}, "no external input 'dark'"),
                       ({"light": [1, 2]}, "gives 2 drives, fewer than the 3"),
                       ({"light": 16}, "must be an integer in 0..15"),
                       ({"light": [1, -1, 0]}, "drive 1 must be"),
                       ({"light": 1.5}, "must be an integer"),
                       (np.zeros((3, 2), int), "(3, 1)"),
                       (np.full((3, 1), 16), "0..15")):
        with pytest.raises(InputError) as e:
            b.check_inputs(bad, 3)
        assert words in str(e.value), (words, str(e.value))


def test_the_inputs_file(tmp_path):
    b = Brain.load(EXAMPLE)
    x = b.load_inputs(BRAINS / "loop3.inputs.json", 48)
    assert x.shape == (48, 1) and x[:5, 0].tolist() == [6] * 5
    p = tmp_path / "in.json"
    for doc, error, words in (({"format": "cbm-brain", "version": 1}, FileFormatError, "not a brain inputs file"),
                              ({"format": "cbm-brain-inputs", "version": 3}, FileFormatError, "version 3"),
                              ({"format": "cbm-brain-inputs", "version": 1, "inputs": []}, FileFormatError, "'inputs' must"),
                              ({"format": "cbm-brain-inputs", "version": 1, "inputs": {"light": [20]}},
                               InputError, "light")):
        p.write_text(json.dumps(doc))
        with pytest.raises(error) as e:
            b.load_inputs(p, 1)
        assert str(e.value).startswith(f"{p}: ") and words in str(e.value), str(e.value)
