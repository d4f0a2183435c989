"""Shared fixtures: the repository's paths, the `dispick` CLI binary and a simulated frame."""

import os
import pathlib
import shutil

import pytest

import dispick

REPO = pathlib.Path(__file__).resolve().parents[2]
SHARED_RGBD = REPO.parent / "shared" / "data" / "rgbd"


def shared_frames():
    """The frame folders of ../shared/data/rgbd (empty when ../shared is absent)."""
    if not SHARED_RGBD.is_dir():
        return []
    return sorted(p for p in SHARED_RGBD.iterdir() if (p / "camera.json").is_file())


def cli_binary():
    """The `dispick` binary: $DISPICK_BIN, else target/release or target/debug, else PATH."""
    env = os.environ.get("DISPICK_BIN")
    if env:
        return pathlib.Path(env)
    for profile in ("release", "debug"):
        p = REPO / "target" / profile / "dispick"
        if p.is_file():
            return p
    found = shutil.which("dispick")
    return pathlib.Path(found) if found else None


@pytest.fixture(scope="session")
def cli():
    b = cli_binary()
    if b is None or not b.is_file():
        if os.environ.get("CI"):
            pytest.fail("no dispick binary (set DISPICK_BIN or run cargo build -p dispick-cli)")
        pytest.skip("no dispick binary: build it with `cargo build -p dispick-cli`")
    return b


@pytest.fixture(scope="session")
def sim_frame():
    """(color, depth, K, background, workspace) of a simulated heap of five objects."""
    sim = dispick.Simulation(objects=5)
    sim.new_heap(3, 0)
    color, depth, K = sim.observe()
    return color, depth, K, sim.background(), sim.workspace()
