"""``pvp-hitl eval``: metrics of a saved run, a video with takeovers marked, and a blank video as one line."""

import json

import numpy as np

from pvp_hitl import cli


def test_a_video_of_blank_frames_is_an_error_that_names_the_cause_and_the_fix(run_dir, tmp_path, monkeypatch,
                                                                              capsys):
    from pvp_hitl.tasks.minigrid import MiniGridTask

    blank = np.zeros((64, 64, 3), np.uint8)  # a renderer that draws nothing
    monkeypatch.setattr(MiniGridTask, "render", lambda self: blank)
    video = tmp_path / "blank.mp4"
    assert cli.main(["eval", str(run_dir), "--episodes", "1", "--video", str(video)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "frames are blank" in err and "SDL_VIDEODRIVER=offscreen" in err


def test_pvp_hitl_eval_gives_metrics_and_a_video_with_takeovers_marked(run_dir, tmp_path, capsys):
    video = tmp_path / "episodes.mp4"
    assert cli.main(["eval", str(run_dir), "--episodes", "2", "--human", "simulated", "--video", str(video)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["episodes"] == 2 and 0 <= result["takeover_rate"] <= 1 and video.stat().st_size > 1000
    import imageio.v2 as imageio

    reader = imageio.get_reader(video)
    assert reader.count_frames() == result["steps"]
    top = [reader.get_data(i)[1:4, 20:-20].reshape(-1, 3).mean(axis=0) for i in range(result["steps"])]
    red = [bool(r > 150 and g < 100) for r, g, _ in top]  # the border survives the codec as red-ish
    assert sum(red) == round(result["takeover_rate"] * result["steps"])
