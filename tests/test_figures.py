"""Figures and the report: checked for content (size, not blank), not only existence."""

import json
import re

import numpy as np
import pytest
from PIL import Image

from ljbreak_sweeplib import ljbreak, tiny_run

from ljbreak import figures


def check_image(path, min_w=300, min_h=150):
    """Open a PNG/GIF, check its size and that it is not blank; return the RGB array."""
    img = Image.open(path)
    w, h = img.size
    assert w >= min_w and h >= min_h, (path, img.size)
    rgb = np.asarray(img.convert("RGB"), dtype=float)
    assert rgb.std() > 10.0, f"{path} is (nearly) blank: pixel std {rgb.std():.2f}"
    return rgb


def coloured_fraction(rgb):
    """Share of pixels that are neither grey nor white (the data's colour map)."""
    spread = rgb.max(axis=2) - rgb.min(axis=2)
    return float((spread > 40).mean())


@pytest.mark.parametrize("color", ["damage", "displacement"])
def test_snapshot_panels(tiny_weak_run, tmp_path, color):
    path = figures.snapshot_panels(tiny_weak_run, tmp_path / "snap.png", times=[0, 10, 30], color=color)
    rgb = check_image(path, 600, 400)
    assert coloured_fraction(rgb) > 0.02  # the layer is drawn in colour


def test_snapshots_show_the_layer_falling(tiny_weak_run, tmp_path):
    """The lowest soil particle is lower at the end than at t = 0 (sagging layer)."""
    res = figures.Run(tiny_weak_run).results
    (first, obstacle0), (last, obstacle1) = res.snapshot(0), res.snapshot(len(res.frame_time) - 1)
    assert last["y"].min() < first["y"].min() - 1.0
    assert len(obstacle1["x"]) < len(obstacle0["x"])  # the gap


def test_sweep_panels_and_curves(tiny_weak_run, tmp_path):
    other = tiny_run(tiny_weak_run.parent / "strong", preset="strong")
    p = figures.sweep_panels([tiny_weak_run, other], tmp_path / "sweep.png", times=[2, 15, 30])
    rgb = check_image(p, 800, 200)
    assert coloured_fraction(rgb) > 0.02
    c = figures.curves([tiny_weak_run, other], tmp_path / "curves.png", t_remove=2)
    check_image(c, 500, 400)


@pytest.mark.parametrize("fn", ["energy_plot", "damage_map", "profile_plot"])
def test_run_figures(tiny_weak_run, tmp_path, fn):
    path = getattr(figures, fn)(tiny_weak_run, tmp_path / f"{fn}.png")
    check_image(path, 400, 150)


def test_movie(tiny_weak_run, tmp_path):
    gif = figures.movie(tiny_weak_run, tmp_path / "m.gif", max_frames=6)
    if gif is None:
        pytest.skip("no Pillow writer")
    img = Image.open(gif)
    assert getattr(img, "n_frames", 1) == 6
    check_image(gif, 300, 100)


def test_report_of_a_sweep(tmp_path):
    from ljbreak_sweeplib import TINY
    out = tmp_path / "s"
    sets = [a for k, v in TINY.items() for a in ("--set", f"{k}={v}")]
    # "bad" passes the deck's value checks but cannot come to rest in stage 1 (its own seed:
    # no stage-1 restart to reuse), so it fails at run time
    p = ljbreak("sweep", out, *sets, "--run", "name=weak preset=weak",
                "--run", "name=bad stack_tmax=5 seed=7", "--no-progress")
    assert p.returncode == 1, p.stderr[-2000:]   # one run failed: reported, not fatal
    md = (out / "report.md").read_text()
    assert "| weak |" in md and "Runs that did not finish" in md and "stack_tmax" in md
    images = re.findall(r"^!\[[^\]]*\]\(([^)]+)\)$", md, re.M)
    assert len(images) >= 8
    for rel in images:
        check_image(out / rel, 300, 100)
    assert "movie.gif" in md
    assert json.loads((out / "sweep.json").read_text())["runs"][0]["name"] == "weak"


@pytest.mark.python_only
def test_short_labels_drop_what_every_run_shares():
    labels = ["size=small dump_bonds=no a=0.5 seed=1", "size=small dump_bonds=no a=1 seed=1", "weak"]
    assert figures.short_labels(labels[:2]) == ["a=0.5", "a=1"]
    assert figures.short_labels(labels) == labels          # nothing shared by all three
    assert figures.short_labels(["x=1", "x=1"]) == ["x=1", "x=1"]   # nothing left: kept whole
