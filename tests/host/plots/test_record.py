"""``cbm replay`` end to end, and its errors."""

import json

import numpy as np
import pytest

from machine import Chromosome, MachineConfig, random_chromosomes
from host.robot.interface import BrainInterface
from host.commands.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def chromosome(tmp_path_factory):
    cfg = BrainInterface().config
    # a random module that (with today's generator) drives off and crashes into the first box
    segs = random_chromosomes(cfg, 400, np.random.default_rng(7))[107]
    path = tmp_path_factory.mktemp("chrom") / "c.json"
    Chromosome(segs, cfg.size, "cho-song").save(path)
    return str(path)


def run(argv, capsys):
    rc = main(["replay"] + argv)
    out, err = capsys.readouterr()
    return rc, out, err


def test_replay_writes_the_figures_and_the_trace(chromosome, tmp_path, capsys):
    out_dir = tmp_path / "out"
    rc, out, err = run([chromosome, "--out", str(out_dir), "--samples", "400", "--seed", "3"], capsys)
    assert rc == 0, err
    for name in ("trajectory.png", "activations.png"):
        data = (out_dir / name).read_bytes()
        assert data.startswith(PNG) and len(data) > 5000
    assert (out_dir / "replay.gif").read_bytes().startswith(b"GIF8")
    doc = json.loads((out_dir / "trace.json").read_text())
    assert doc["format"] == "cbm-replay-trace" and doc["seed"] == 3
    res, tr, trials = doc["result"], doc["trace"], doc["trials"]
    assert len(trials) == doc["params"]["trials"]["trials"] == 3
    # the trace is trial 0's; the result sums and averages the trials
    assert len(tr["samples"]) == trials[0]["samples"] <= 400
    assert res["samples"] == sum(t["samples"] for t in trials)
    assert res["fitness"] == np.mean([t["fitness"] for t in trials])
    assert len({(t["start"]["x"], t["start"]["y"]) for t in trials}) == 3     # jittered starts
    s0 = tr["samples"][0]
    assert set(s0) >= {"x", "y", "heading_deg", "sensors", "inputs", "channel_sums", "motors", "fitness"}
    assert len(s0["sensors"]) == 8 and len(s0["inputs"]) == 4 and len(s0["motors"]) == 2
    assert tr["samples"][-1]["fitness"] == trials[0]["fitness"]
    assert doc["params"]["max_samples"] == 400
    assert f"mean fitness {res['fitness']:.4f}" in out


def test_replay_without_noise_repeats_exactly(chromosome, tmp_path, capsys):
    # without jitter the seed only draws noise: with the noise off, another seed is the same run
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"trials": {"trials": 1, "jitter_x": 0, "jitter_y": 0,
                                             "jitter_heading_deg": 0}}))
    docs = []
    for k, seed in enumerate(("1", "2")):
        d = tmp_path / f"o{k}"
        assert run([chromosome, "--out", str(d), "--samples", "150", "--no-noise", "--seed", seed,
                    "--params", str(params)], capsys)[0] == 0
        docs.append(json.loads((d / "trace.json").read_text()))
    assert docs[0]["trace"] == docs[1]["trace"]
    assert docs[0]["params"]["robot"]["sensor_noise"] is False


def test_replay_takes_parameters_and_another_world(chromosome, tmp_path, capsys):
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"interface": {"burst_steps": 8}, "max_samples": 20}))
    rc, out, err = run([chromosome, "--out", str(tmp_path / "o"), "--params", str(params),
                        "--world", "octagon"], capsys)
    assert rc == 0, err
    doc = json.loads((tmp_path / "o" / "trace.json").read_text())
    assert doc["params"]["interface"]["burst_steps"] == 8 and doc["world"]["name"] == "octagon"
    assert all(t["samples"] <= 20 for t in doc["trials"])


def _one_line_error(rc, out, err, *words):
    assert rc == 2
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    for w in words:
        assert w in err


def test_missing_chromosome_file(tmp_path, capsys):
    _one_line_error(*run([str(tmp_path / "none.json"), "--out", str(tmp_path)], capsys), "none.json")


def test_chromosome_for_another_box(tmp_path, capsys):
    cfg = MachineConfig("6x6x6", "cho-song")
    p = tmp_path / "c6.json"
    Chromosome(random_chromosomes(cfg, 1, 0)[0], (6, 6, 6)).save(p)
    _one_line_error(*run([str(p), "--out", str(tmp_path)], capsys), "6x6x6", "8x8x8")


def test_bad_world_file_names_the_field(chromosome, tmp_path, capsys):
    w = tmp_path / "w.json"
    w.write_text(json.dumps({"format": "cbm-world", "version": 1, "name": "x", "units": "mm",
                             "size": [1000, 1000], "centre": [500, 500],
                             "boundary": [[0, 0], [1000, 0], [1000, 1000], [0, 1000], [0, 0]]}))
    _one_line_error(*run([chromosome, "--world", str(w), "--out", str(tmp_path)], capsys),
                    "w.json", "start")
    _one_line_error(*run([chromosome, "--world", "nowhere", "--out", str(tmp_path)], capsys), "nowhere")


def test_bad_sample_count_and_params_file(chromosome, tmp_path, capsys):
    _one_line_error(*run([chromosome, "--samples", "0", "--out", str(tmp_path)], capsys), "--samples")
    p = tmp_path / "p.json"
    p.write_text(json.dumps({"interface": {"region_sizes": [2, 4, 12]}}))
    _one_line_error(*run([chromosome, "--params", str(p), "--out", str(tmp_path)], capsys),
                    "p.json", "region_sizes")


def test_out_must_be_a_folder(chromosome, tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    _one_line_error(*run([chromosome, "--out", str(f)], capsys), "--out", "not a folder")


def test_replay_on_the_verilated_machine_gives_the_same_trace(tmp_path):
    cfg = BrainInterface().config
    path = tmp_path / "c.json"
    Chromosome(random_chromosomes(cfg, 1, np.random.default_rng(4), seed_probability=0.1)[0],
               cfg.size, cfg.preset.name).save(path)
    traces = {}
    for dev in ("emulator", "verilator"):              # the default parameters
        out = tmp_path / dev
        assert main(["replay", str(path), "--samples", "150", "--device", dev, "--out", str(out)]) == 0
        traces[dev] = json.loads((out / "trace.json").read_text())
    assert traces["emulator"]["trace"] == traces["verilator"]["trace"]
    assert traces["emulator"]["result"] == traces["verilator"]["result"]


def test_replay_refuses_an_unknown_device(tmp_path, capsys):
    cfg = BrainInterface().config
    path = tmp_path / "c.json"
    Chromosome(random_chromosomes(cfg, 1, 0)[0], cfg.size, cfg.preset.name).save(path)
    assert main(["replay", str(path), "--device", "fpga", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        "cbm replay: error: unknown device 'fpga'; devices: engine, emulator, sim, verilator")


def test_replay_takes_an_evolution_run_configuration(tmp_path):
    from host.evolution.experiment import EvolutionConfig
    from host.robot.episode import EpisodeParams
    from host.robot.interface import InterfaceParams
    cfg = EvolutionConfig(EpisodeParams(InterfaceParams(burst_steps=5), max_samples=30), world="octagon")
    (tmp_path / "config.json").write_text(json.dumps(cfg.to_dict()))
    bi = BrainInterface(InterfaceParams(burst_steps=5))
    path = tmp_path / "c.json"
    Chromosome(random_chromosomes(bi.config, 1, 0)[0], bi.config.size, "cho-song").save(path)
    out = tmp_path / "o"
    assert main(["replay", str(path), "--params", str(tmp_path / "config.json"), "--out", str(out)]) == 0
    doc = json.loads((out / "trace.json").read_text())
    assert doc["world"]["name"] == "octagon"
    assert doc["params"]["interface"]["burst_steps"] == 5
    assert all(t["samples"] <= 30 for t in doc["trials"])
