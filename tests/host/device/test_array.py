"""Module array chips under Verilator (``VerilatorDevice(..., modules_per_chip=K)``,
``host.device.array``): the robot loop on chips of two modules gives the emulator's run bit
for bit, every command's cycle count is checked against the timing model through each
module's STATUS, and the modules of one chip run their bursts at the same time."""

import numpy as np
import pytest

from host.device import DeviceBackend
from host.device.emulator import EmulatorDevice
from host.device.verilator import VerilatorDevice
from host.robot.episode import EpisodeParams, evaluate
from host.robot.interface import BrainInterface, InterfaceParams
from machine import Design, MachineConfig, random_chromosomes
from machine.errors import ConfigError
from gateware_check import chromosomes_for

IFACE = InterfaceParams(size=(5, 5, 5), region_sizes=(1, 2, 3), burst_steps=8)
PARAMS = EpisodeParams(interface=IFACE, max_samples=200)

#: the compiled engine, the CoDi back end of these evaluations
ENGINE = DeviceBackend("engine")


def test_the_robot_run_on_module_arrays_is_the_emulators():
    cfg = BrainInterface(IFACE).config
    pop = random_chromosomes(cfg, 40, np.random.default_rng(0), seed_probability=0.15)
    ref = evaluate(pop, None, range(40), PARAMS, backend=ENGINE)
    moved = np.hypot(ref.final_pose[:, 0] - 500, ref.final_pose[:, 1] - 150) > 20
    pick = [int(i) for i in np.flatnonzero(moved)][:3]
    assert len(pick) == 3
    want = evaluate(pop[pick], None, pick, PARAMS, trace_robot=0, backend=ENGINE)
    got = evaluate(pop[pick], None, pick, PARAMS, trace_robot=0,
                   backend=DeviceBackend("verilator", modules_per_chip=2))   # chips of 2 + 1
    assert np.array_equal(want.fitness, got.fitness) and np.array_equal(want.samples, got.samples)
    assert np.array_equal(want.crashed, got.crashed)
    assert np.array_equal(want.trace.poses, got.trace.poses)
    assert np.array_equal(want.trace.channel_sums, got.trace.channel_sums)
    assert want.samples.sum() >= 200


def test_the_modules_of_a_chip_overlap_and_match_the_golden_model():
    cfg = MachineConfig("4x4x4")
    design = Design(cfg, 2)
    rng = np.random.default_rng(2)
    segs = chromosomes_for(cfg, 3, rng)
    drives = rng.integers(0, cfg.drive_max + 1, (3, cfg.n_inputs))
    emu = EmulatorDevice(design, 3)
    arr = VerilatorDevice(design, 3, modules_per_chip=3)          # timing checked per module
    emu.load_genotype(segs)
    arr.load_genotype(segs)
    assert [v.tolist() for v in arr.grow()] == [v.tolist() for v in emu.grow()]
    chip = arr._transports[0].chip
    clock = chip._stream.__self__                     # the chip's Verilated model
    t0 = clock.cycle
    arr.signal(drives, 200)
    emu.signal(drives, 200)
    overlapped = clock.cycle - t0
    assert np.array_equal(arr.read_outputs(), emu.read_outputs())
    assert np.array_equal(arr.read_phenotype(), emu.read_phenotype())
    alone = design.timing.signal(200)
    # three bursts of `alone` cycles each, at once: little more than one of them
    assert alone < overlapped < 1.2 * alone, (overlapped, alone)
    assert chip.modules == 3
    # keep modules 0 and 2: they still answer, and the chip is closed with its last one
    kept = arr.select(np.array([True, False, True]))
    assert np.array_equal(kept.read_outputs(), emu.read_outputs()[[0, 2]])
    kept.close()
    assert clock._h is None


def test_a_plain_machine_is_not_taken_for_an_array(monkeypatch):
    """A chip that answers MODULE as an unknown command is refused with one clear error."""
    from host.device import verilator as vdev
    from host.device.base import DeviceError
    design = Design(MachineConfig("4x4x4"), 1)
    real = vdev.build_library
    monkeypatch.setattr(vdev, "build_library", lambda d, modules=1, **k: real(d, **k))
    dev = VerilatorDevice(design, 2, modules_per_chip=2)
    with pytest.raises(DeviceError, match=r"MODULE 0: .*acknowledge opcode 0xff, expected 0x30 "
                                          r"\(not a module array\?\)"):
        dev.status()
    dev.close()


def test_bad_modules_per_chip():
    design = Design(MachineConfig("4x4x4"), 1)
    with pytest.raises(ConfigError, match=r"^modules_per_chip must be an integer in 1..256, not 0$"):
        VerilatorDevice(design, 2, modules_per_chip=0)
