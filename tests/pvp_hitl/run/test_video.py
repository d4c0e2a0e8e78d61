"""The eval video (pvp_hitl/run/video.py): cut to the scene, one size, an episode/step overlay, blank refused."""

import imageio.v2 as imageio
import numpy as np
import pytest

from pvp_hitl.run.video import MARGIN, MIN_SIDE, EpisodeVideo, overlay, scene_box


def _scene(h, w, top, left, size):
    frame = np.zeros((h, w, 3), np.uint8)
    frame[top:top + size[0], left:left + size[1]] = (100, 100, 100)
    return frame


def test_the_scene_box_is_what_differs_from_the_background_with_a_margin():
    assert scene_box(_scene(800, 800, 10, 20, (96, 128))) == (10 - MARGIN, 106 + MARGIN, 20 - MARGIN, 148 + MARGIN)
    assert scene_box(np.zeros((64, 64, 3), np.uint8)) == (0, 64, 0, 64)  # all background: the whole frame


def test_a_minigrid_frame_is_mostly_background_and_is_cut_to_its_rooms():
    from pvp_hitl.tasks import make_task

    task = make_task("minigrid-tworoom", render_mode="rgb_array")
    task.reset(seed=0)
    frame = task.render()
    top, bottom, left, right = scene_box(frame)
    assert (bottom - top) * (right - left) < 0.5 * frame.shape[0] * frame.shape[1]
    task.close()


def test_the_overlay_writes_into_the_bottom_left_and_nowhere_else():
    frame = np.full((120, 200, 3), 90, np.uint8)
    out = overlay(frame, "episode 1  step 7")
    changed = np.argwhere(np.any(out != frame, axis=-1))
    assert changed.size and changed[:, 0].min() > 120 // 2 and changed[:, 1].max() < 200 // 2


def test_a_video_of_episodes_with_rooms_of_different_sizes_has_one_size(tmp_path):
    video = EpisodeVideo(tmp_path / "v.mp4")
    for episode, size in ((1, (96, 128)), (2, (160, 80))):
        video.new_episode()
        for step in (1, 2):
            video.add(_scene(800, 800, 40 * episode, 30, size), episode=episode, step=step, takeover=step == 2)
    video.close()
    video.check_drawn()
    frames = [f for f in imageio.get_reader(tmp_path / "v.mp4")]
    assert len(frames) == 4 and len({f.shape for f in frames}) == 1
    assert max(frames[0].shape[:2]) == MIN_SIDE  # the first room, grown to the video's least side


def test_all_blank_frames_are_refused_after_the_file_is_written(tmp_path):
    video = EpisodeVideo(tmp_path / "blank.mp4")
    video.add(np.zeros((64, 64, 3), np.uint8), episode=1, step=1, takeover=False)
    video.close()
    with pytest.raises(RuntimeError, match="frames are blank .* SDL_VIDEODRIVER=offscreen"):
        video.check_drawn()
    assert (tmp_path / "blank.mp4").stat().st_size > 0
