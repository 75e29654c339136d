"""host.plots.animation: replay.gif of one run, every frame a state of the trace."""

import numpy as np
from PIL import Image

from host.device import DeviceBackend
from host.plots.animation import _frame_samples, write_replay_gif
from host.robot.episode import EpisodeParams, evaluate
from host.robot.interface import BrainInterface
from host.robot.world import default_world
from machine import random_chromosomes


def test_frame_samples_cover_the_run_and_end_on_its_last_sample():
    assert _frame_samples(5, 150) == [0, 1, 2, 3, 4]
    ks = _frame_samples(1000, 150)
    assert ks[0] == 0 and ks[-1] == 999 and len(ks) <= 151
    assert _frame_samples(0, 10) == []


def test_replay_gif_is_an_animation_of_the_trace(tmp_path):
    params = EpisodeParams(max_samples=30)
    cfg = BrainInterface(params.interface).config
    segs = random_chromosomes(cfg, 1, np.random.default_rng(2), seed_probability=0.1)
    world = default_world()
    res = evaluate(segs, world, [3], params, backend=DeviceBackend("engine"), trace_robot=0)
    out = tmp_path / "replay.gif"
    write_replay_gif(world, res.trace, out, max_frames=10)
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == len(_frame_samples(int(res.samples[0]), 10))
    assert [p.name for p in tmp_path.iterdir()] == ["replay.gif"]       # no temporary left
