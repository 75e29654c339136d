"""The serial device: the link's frames and CRC, and the Verilated serial top (machine, link,
UART) driven through pyserial's ``socket://`` over a loopback TCP bridge: the protocol
scenario and a short robot episode bit-identical to the emulator, cycle-checked, also with
bytes dropped and corrupted on purpose in both directions (detected and repaired) and with
the host's baud 3 % off the board's; the frame format against frames written by hand."""

import binascii

import numpy as np
import pytest

from machine import serial_format as fmt
from host.device import DeviceBackend, DeviceError, open_device
from host.device.verilator_serial import ByteFaults, VerilatedSerial
from host.robot.episode import EpisodeParams, evaluate
from host.robot.interface import BrainInterface, InterfaceParams
from machine import Design, random_chromosomes
from protocol_checks import check_device_against_golden


# ---------------------------------------------------------------------------- the format

def test_crc16_is_ccitt_false():
    assert fmt.crc16(b"123456789") == 0x29B1
    assert fmt.crc16(b"") == 0xFFFF


def test_frames_round_trip_and_damage_is_seen():
    words = [0x12345678, 0, 0xFFFFFFFF]
    frame = fmt.encode_frame(fmt.DEVICE_SYNC, fmt.DATA_LAST, 7, words)
    assert len(frame) == 4 + 12 + 2 and frame[:4] == bytes([0xA5, 0x11, 7, 3])
    dec = fmt.FrameDecoder(fmt.DEVICE_SYNC)
    assert dec.feed(b"\x00\x13" + frame[:5]) == []                 # garbage, then half a frame
    assert dec.feed(frame[5:]) == [(fmt.DATA_LAST, 7, words, True)]
    assert dec.skipped == 2
    for i in range(1, len(frame)):
        bad = bytearray(frame)
        bad[i] ^= 0x10
        got = fmt.FrameDecoder(fmt.DEVICE_SYNC).feed(bytes(bad) + frame)
        # the damaged frame is never taken for a good one (a bad length may also swallow
        # the good frame behind it: the host's timeout repairs that)
        assert all(f == (fmt.DATA_LAST, 7, words, True) or not f[3] for f in got), i
        assert sum(f[3] for f in got) <= 1


#: frames written out by hand from the format (machine.serial_format's docstring); the CRCs
#: from binascii.crc_hqx(body, 0xFFFF), another CRC-16/CCITT-FALSE than fmt.crc16
KNOWN_FRAMES = [
    ((fmt.HOST_SYNC, fmt.RESET, 0, []), "5a 03 00 00 95 cc"),
    ((fmt.HOST_SYNC, fmt.RACK, 7, []), "5a 02 07 00 3b 6b"),
    ((fmt.HOST_SYNC, fmt.CMD, 1, [0x20000000]), "5a 01 01 01 00 00 00 20 82 3c"),
    ((fmt.HOST_SYNC, fmt.CMD, 0xFF, [0x21000000 | 300, 1, 0x0A0B0C0D]),
     "5a 01 ff 03 2c 01 00 21 01 00 00 00 0d 0c 0b 0a 09 c0"),
    ((fmt.DEVICE_SYNC, fmt.DATA_LAST, 2, [0xDEADBEEF, 0x20010005]),
     "a5 11 02 02 ef be ad de 05 00 01 20 d4 a6"),
    ((fmt.DEVICE_SYNC, fmt.CACK, 1, []), "a5 20 01 00 79 6b"),
]


def test_crc16_agrees_with_binascii():
    """fmt.crc16 against the standard library's CRC-CCITT (same polynomial, no reflection)
    started at 0xFFFF, on data of every length up to 40."""
    data = bytes(np.random.default_rng(3).integers(0, 256, 40, dtype=np.uint8))
    for n in range(len(data) + 1):
        assert fmt.crc16(data[:n]) == binascii.crc_hqx(data[:n], 0xFFFF), n
    assert fmt.crc16(data[20:], fmt.crc16(data[:20])) == fmt.crc16(data)     # continued


@pytest.mark.parametrize("fields,wire", KNOWN_FRAMES,
                         ids=["reset", "rack", "cmd", "cmd-3-words", "data-last", "cack"])
def test_frames_are_the_hand_written_bytes(fields, wire):
    """encode_frame against frames transcribed by hand: SYNC, type, seq, n, each word
    little-endian, CRC high byte first."""
    assert fmt.encode_frame(*fields) == bytes.fromhex(wire)


def test_the_decoder_reads_hand_written_frames_a_byte_at_a_time():
    """Device frames between stray bytes, fed one byte at a time (every partial header and
    body seen): each frame once, in order; a frame with a wrong CRC is not ok."""
    stream = b"\x00\x5a" + bytes.fromhex("a5 11 02 02 ef be ad de 05 00 01 20 d4 a6") + b"\x13"
    stream += bytes.fromhex("a5 20 01 00 79 6b") + bytes.fromhex("a5 21 04 00 00 00")
    dec, got = fmt.FrameDecoder(fmt.DEVICE_SYNC), []
    for b in stream:
        got += dec.feed(bytes([b]))
    assert got == [(fmt.DATA_LAST, 2, [0xDEADBEEF, 0x20010005], True), (fmt.CACK, 1, [], True),
                   (fmt.CNAK, 4, [], False)]
    assert dec.skipped == 3


def test_a_port_with_no_machine_is_one_clear_error(small_config):
    with pytest.raises(DeviceError, match=r"cannot open serial port 'socket://127.0.0.1:1'"):
        open_device("serial:socket://127.0.0.1:1", Design(small_config, 2), 1)


def test_one_port_per_module(small_config):
    with pytest.raises(DeviceError, match=r"the serial device has 1 machine\(s\) .*this run needs 2"):
        open_device("serial:loop://", Design(small_config, 2), 2)


# ---------------------------------------------------------------------------- the Verilated top

@pytest.fixture(scope="module")
def small_design(small_config):
    return Design(small_config, 2)


def test_serial_machine_matches_the_golden_model(small_design, small_config, small_population):
    with VerilatedSerial(small_design, divisor=8) as bridge:
        dev = open_device("serial:" + bridge.url, small_design, 1, timeout=0.5)
        try:
            check_device_against_golden(dev, small_config, small_population[:1], bursts=6)
        finally:
            dev.close()
        assert bridge.bad_frames == 0
    assert dev.stats["cmd_naks"] == dev.stats["rsp_bad"] == 0


@pytest.mark.parametrize("host_bit_cycles", [8.24, 7.76], ids=["host-slow", "host-fast"])
def test_a_host_whose_baud_is_off_by_a_few_percent(small_design, small_config, small_population,
                                                   host_bit_cycles):
    """The host's bit period 3 % longer / shorter than the board's 8 cycles, both directions:
    every byte arrives, none with a bad stop bit, no frame refused or resent.  (Little more
    fits 8 cycles a bit: a character 76 cycles long, 3.75 % fast, has its stop bit sampled in
    the next start bit.)"""
    with VerilatedSerial(small_design, divisor=8, host_bit_cycles=host_bit_cycles) as bridge:
        dev = open_device("serial:" + bridge.url, small_design, 1, timeout=0.5)
        try:
            check_device_against_golden(dev, small_config, small_population[:1], bursts=2)
        finally:
            dev.close()
        assert bridge.host_bit_cycles == pytest.approx(host_bit_cycles, abs=1 / 256)
        assert (bridge.bad_frames, bridge.framing_errors) == (0, 0)
    s = dev.stats
    assert s["cmd_naks"] == s["cmd_timeouts"] == s["rsp_bad"] == s["rsp_timeouts"] == 0


def test_damaged_bytes_are_detected_and_repaired(small_design, small_config, small_population):
    faults = ByteFaults(drop_to_device={300, 1000}, flip_to_device={150, 700, 1500},
                        drop_to_host={200, 900}, flip_to_host={100, 600, 1300})
    with VerilatedSerial(small_design, divisor=8, faults=faults) as bridge:
        dev = open_device("serial:" + bridge.url, small_design, 1, timeout=0.2)
        try:
            check_device_against_golden(dev, small_config, small_population[:1], bursts=6)
        finally:
            dev.close()
        refused = bridge.bad_frames
    assert len(faults.done) == 10                          # every planned fault happened
    s = dev.stats
    # every damaged host frame was refused by the machine (never run) and sent again;
    # every damaged machine frame was seen by the host and asked for again
    assert refused >= 5 and s["cmd_naks"] + s["cmd_timeouts"] >= 5
    assert s["rsp_bad"] + s["rsp_timeouts"] >= 5


def _robot_setup(activity="fired", seed=0):
    params = EpisodeParams(interface=InterfaceParams(size=(6, 6, 4), region_sizes=(1, 2, 3),
                                                     output_size=2, burst_steps=6,
                                                     neuron_activity=activity),
                           max_samples=12)
    cfg = BrainInterface(params.interface).config
    segs = random_chromosomes(cfg, 1, np.random.default_rng(seed), seed_probability=0.3,
                              growth_bit_probability=0.4)
    return params, cfg, segs


@pytest.mark.parametrize("faulty,activity", [(False, "fired"), (True, "fired"), (False, "input")],
                         ids=["clean", "faults", "clean-input"])
def test_a_robot_episode_over_the_serial_line_is_the_emulators(faulty, activity):
    # "input": a chromosome whose output neurons' signed inputs change the run
    params, cfg, segs = _robot_setup(activity, seed=4 if activity == "input" else 0)
    want = evaluate(segs, "octagon", [5], params, backend=DeviceBackend("emulator"),
                    trace_robot=0)
    if activity == "input":
        fired_params, _, _ = _robot_setup("fired")
        fired = evaluate(segs, "octagon", [5], fired_params, backend=DeviceBackend("emulator"),
                         trace_robot=0)
        assert not np.array_equal(fired.trace.channel_sums, want.trace.channel_sums)
    faults = ByteFaults(flip_to_device={400, 1900}, drop_to_device={1200},
                        flip_to_host={800}, drop_to_host={1500}) if faulty else None
    with VerilatedSerial(Design(cfg, 2), divisor=8, faults=faults) as bridge:
        got = evaluate(segs, "octagon", [5], params, trace_robot=0,
                       backend=DeviceBackend("serial:" + bridge.url, lanes=2, timeout=0.2))
    for k in ("fitness", "lap", "crashed", "samples", "final_pose", "growth_ticks",
              "growth_stable", "neurons"):
        assert np.array_equal(getattr(got, k), getattr(want, k)), k
    for k in ("poses", "channel_sums", "motors"):
        assert np.array_equal(getattr(got.trace, k), getattr(want.trace, k)), k
    assert np.abs(want.trace.motors).sum() > 0, "the module should drive the motors"
    assert got.samples[0] > 0
    if faulty:
        assert len(faults.done) == 5


# ---------------------------------------------------------------------------- ports that hold no machine
#
# What a port may hold instead of a machine of this configuration (fake_serial.FakePort):
# each is one DeviceError naming the port, within a bounded time (a device that waited for
# ever would fail the thread's join here instead of hanging the test run).

import threading                                            # noqa: E402
import time                                                 # noqa: E402

from fake_serial import FakePort                            # noqa: E402
from machine.protocol import info_words                         # noqa: E402
from host.device import probe_device                        # noqa: E402
from host.device import serial as serial_dev                # noqa: E402
from machine import MachineConfig                           # noqa: E402


def _probe_in_time(spec, design, seconds=20):
    """``probe_device(spec, design)`` in a thread: the exception it raised (None if none)
    and the seconds it took; it must end within ``seconds``."""
    box, t0 = {}, time.monotonic()

    def run():
        try:
            probe_device(spec, design)
            box["error"] = None
        except BaseException as e:                           # noqa: BLE001 (reported below)
            box["error"] = e
    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(seconds)
    assert not t.is_alive(), f"probing {spec} did not end within {seconds} s"
    return box["error"], time.monotonic() - t0


@pytest.fixture
def quick_reset(monkeypatch):
    monkeypatch.setattr(serial_dev, "RESET_WAIT_S", 1.0)


@pytest.mark.parametrize("mode", ["silent", "garbage"])
def test_a_port_with_no_machine_behind_it_is_refused_in_bounded_time(small_design, quick_reset, mode):
    with FakePort(mode) as port:
        err, took = _probe_in_time("serial:" + port.url, small_design)
    assert isinstance(err, DeviceError), err
    assert str(err).startswith(f"serial port {port.url}: no machine answered the link reset within ")
    assert took < 5


def test_a_port_whose_other_end_goes_away_is_one_clear_error(small_design):
    with FakePort("close") as port:
        err, _ = _probe_in_time("serial:" + port.url, small_design)
    assert isinstance(err, DeviceError), repr(err)
    assert str(err).startswith(f"serial port {port.url}: the link failed (")


def test_a_machine_of_this_configuration_passes_the_probe(small_design):
    # the fake machine is a fair stand-in: answering this design's INFO, it is accepted
    with FakePort("machine", info_words(small_design)) as port:
        err, _ = _probe_in_time("serial:" + port.url, small_design)
        assert err is None and port.connections == 1


def test_a_machine_of_another_configuration_is_refused(small_design, small_config):
    other = Design(MachineConfig("6x4x2", "cho-song", input_cells=small_config.input_cells,
                                 channels=small_config.channels), 2)
    with FakePort("machine", info_words(other)) as port:
        err, _ = _probe_in_time("serial:" + port.url, small_design)
    assert isinstance(err, DeviceError), repr(err)
    assert str(err) == (f"serial port {port.url}: INFO does not describe this configuration: "
                        f"X 6 (expected 4)")
    with FakePort("machine", [0xDEADBEEF] + info_words(small_design)[1:]) as port:
        err, _ = _probe_in_time("serial:" + port.url, small_design)
    assert str(err) == (f"serial port {port.url}: INFO does not describe this configuration: no "
                        f"CBM machine of this protocol answered (magic 0xdeadbeef, expected "
                        f"{info_words(small_design)[0]:#010x})")


def test_the_probe_opens_every_port_of_a_list(small_design):
    with FakePort("machine", info_words(small_design)) as good, FakePort("close") as bad:
        err, _ = _probe_in_time(f"serial:{good.url},{bad.url}", small_design)
        assert isinstance(err, DeviceError) and str(err).startswith(f"serial port {bad.url}: ")
        assert good.connections == 1
