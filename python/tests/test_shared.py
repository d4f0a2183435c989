"""decide() on every shared RGB-D frame equals `dispick plan --json` with the same seed."""

import json
import subprocess

import numpy as np
import pytest

import dispick

from conftest import shared_frames

FRAMES = shared_frames()
pytestmark = pytest.mark.skipif(
    not FRAMES, reason="../shared absent: the shared RGB-D frames are not beside the repository"
)


def without_timing(doc):
    doc = dict(doc)
    doc.pop("timing_ms")
    doc.pop("load_ms")
    return doc


def cli_plan(cli, folder, *extra):
    r = subprocess.run(
        [str(cli), "plan", str(folder), *extra], capture_output=True, text=True, timeout=600
    )
    return r.returncode, r.stdout, r.stderr


@pytest.mark.parametrize("folder", FRAMES, ids=[f.name for f in FRAMES])
def test_decide_equals_cli(cli, folder):
    code, out, err = cli_plan(cli, folder, "--seed", "3")
    color, depth, K = dispick.load_frame(folder)
    picker = dispick.Picker("disperse-grasp", seed=3)
    if code == 2:
        # The CLI refuses an implausible frame; the package must refuse it too.
        with pytest.raises(ValueError) as e:
            picker.decide(color, depth, K)
        assert str(e.value).split("implausible frame: ")[-1] in err
        return
    assert code == 0, err
    want = json.loads(out)
    got = picker.decide(color, depth, K).to_dict()
    assert list(got) == list(want)  # the same keys in the same order
    assert without_timing(got) == without_timing(want)
    assert set(got["timing_ms"]) == set(want["timing_ms"])


def test_config_and_workspace_options_equal_cli(cli, tmp_path):
    folder = FRAMES[0]
    color, depth, K = dispick.load_frame(folder)
    h, w = depth.shape
    rect = (w // 10, h // 10, w - w // 10, h - h // 10)
    background = float(np.nanpercentile(depth, 90))
    cfg = tmp_path / "params.toml"
    cfg.write_text("[policy]\ntop_n = 5\nt_global = 1.5\n[gdi]\nhct_m = 0.03\n")
    code, out, err = cli_plan(
        cli, folder, "--seed", "9", "--variant", "disperse-grasp-plus", "--config", str(cfg),
        "--workspace", ",".join(map(str, rect)), "--background", repr(background),
    )
    assert code == 0, err
    want = without_timing(json.loads(out))
    as_dict = {"policy": {"top_n": 5, "t_global": 1.5}, "gdi": {"hct_m": 0.03}}
    for config in (cfg, str(cfg), as_dict):
        p = dispick.Picker("disperse-grasp-plus", seed=9, config=config)
        got = p.decide(color, depth, K, background=background, workspace=rect)
        assert without_timing(got.to_dict()) == want
    # The options matter: the default picker decides otherwise on this frame.
    plain = dispick.Picker("disperse-grasp-plus", seed=9).decide(color, depth, K)
    assert without_timing(plain.to_dict()) != want


def test_hand_eye_equals_cli(cli, tmp_path):
    folder = FRAMES[0]
    cam_to_base = [[0, -1, 0, 0.8], [-1, 0, 0, 0.0], [0, 0, -1, 0.9], [0, 0, 0, 1]]
    he = tmp_path / "HE.json"
    he.write_text(json.dumps({"camera_to_base": cam_to_base}))
    code, out, err = cli_plan(cli, folder, "--hand-eye", str(he), "--robot", "ur10")
    assert code == 0, err
    want = without_timing(json.loads(out))
    assert "robot" in want
    color, depth, K = dispick.load_frame(folder)
    for hand_eye in (str(he), {"camera_to_base": cam_to_base, "robot": "ur10"}):
        got = dispick.Picker().decide(color, depth, K, hand_eye=hand_eye)
        assert without_timing(got.to_dict()) == want
