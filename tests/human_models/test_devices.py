"""The real-human devices, driven headless: SDL's dummy video driver and posted pygame events."""

import os

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"

import threading  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

pygame = pytest.importorskip("pygame")

import pvp_hitl  # noqa: E402
from human_models import Decision, Human, StopRequested  # noqa: E402
from human_models.devices import GamepadHuman, KeyboardHuman, make_device_human  # noqa: E402
from tests.human_models.device_fakes import FakeContinuousTask, FakeDiscreteTask, FakeJoystick  # noqa: E402

TIMEOUT = 5.0  # a blocking bug fails the test instead of hanging the suite


def press(*keys: int) -> None:
    for key in keys:
        pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key))


def release(*keys: int) -> None:
    for key in keys:
        pygame.event.post(pygame.event.Event(pygame.KEYUP, key=key))


@pytest.fixture
def devices():
    """Build devices bound to a task, with an empty event queue; closes them afterwards."""
    made = []

    def make(cls=KeyboardHuman, task=None, **kwargs):
        kwargs = {"countdown": 0, "end_hold": 0, **kwargs}  # no waiting unless a test asks for it
        human = cls(allow_headless=True, **kwargs)
        made.append(human)
        if task is not None:
            human.bind(task)
            pygame.event.clear()  # the window's own events (focus, exposure)
        return human

    yield make
    for human in made:
        human.close()


def in_thread(fn: Callable[[], object]) -> tuple[threading.Thread, dict]:
    out: dict = {}

    def target() -> None:
        try:
            out["value"] = fn()
        except BaseException as err:  # noqa: BLE001 - reported to the test
            out["error"] = err

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    return thread, out


# -- construction -----------------------------------------------------------------------------------
def test_devices_follow_the_protocol_and_open_no_window_before_bind():
    pygame.display.quit()
    human = KeyboardHuman(allow_headless=True)
    assert isinstance(human, Human)
    assert not pygame.display.get_init()  # lazy: nothing opened yet
    with pytest.raises(RuntimeError, match="bind"):
        human.act(None, 0, None)
    human.close()


def test_make_device_human_binds_and_rejects_unknown_kinds(devices):
    human = make_device_human("keyboard", FakeDiscreteTask(), fps=None, allow_headless=True)
    try:
        assert isinstance(human, KeyboardHuman) and human.task is not None
        assert pygame.display.get_surface() is not None
    finally:
        human.close()
    with pytest.raises(ValueError, match="keyboard"):
        make_device_human("wheel", FakeDiscreteTask())


def test_unsupported_action_space_is_refused(devices):
    task = FakeContinuousTask()
    task.action_space = gym.spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
    with pytest.raises(ValueError, match="unsupported action space"):
        devices(task=task)


def test_gamepad_without_joystick_raises_at_construction(monkeypatch):
    monkeypatch.setattr(pygame.joystick, "get_count", lambda: 0)
    with pytest.raises(RuntimeError, match="no gamepad/joystick found"):
        GamepadHuman(allow_headless=True)
    with pytest.raises(RuntimeError, match="no gamepad/joystick found"):
        make_device_human("gamepad", FakeContinuousTask(), allow_headless=True)
    with pytest.raises(RuntimeError, match="no gamepad/joystick found"):
        pvp_hitl.make_novice_env("minigrid-empty", human={"kind": "gamepad", "allow_headless": True})


@pytest.mark.parametrize("make", [
    lambda: KeyboardHuman(),
    lambda: KeyboardHuman(FakeDiscreteTask()),
    lambda: GamepadHuman(joystick=FakeJoystick()),
    lambda: make_device_human("keyboard", FakeContinuousTask()),
    lambda: pvp_hitl.make_novice_env("minigrid-empty", human="keyboard"),
], ids=["keyboard", "keyboard-bound", "gamepad", "by-kind", "novice-env"])
def test_a_device_without_a_real_display_raises_at_construction(make):
    """The dummy driver (as pygame's fallback without a display) shows nobody anything: act() would
    wait forever at 0 steps. Construction refuses unless allow_headless=True."""
    pygame.display.quit()
    with pytest.raises(RuntimeError, match="no real display.*allow_headless=True"):
        make()
    assert not pygame.display.get_init()  # nothing left open


_SIGTERM_SCRIPT = """
import os, signal, sys, time
os.environ["SDL_VIDEODRIVER"] = "dummy"
from tests.human_models.device_fakes import FakeDiscreteTask  # python -c puts the working directory, the root, first
from human_models import StopRequested
from human_models.devices import KeyboardHuman
human = KeyboardHuman(FakeDiscreteTask(), fps=None, allow_headless=True)
os.kill(os.getpid(), signal.SIGTERM)
time.sleep(0.5)
try:
    human._handle()
except StopRequested:
    print("StopRequested")
    sys.exit(0)
print("no stop")
"""


def test_sigterm_is_not_turned_into_the_human_stopping():
    """SDL's own SIGTERM handler posts QUIT, read as a closed window -> StopRequested -> the trainer
    records stopped_by_human. With the device, a SIGTERM must end the process as a signal."""
    import signal
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    proc = subprocess.run([sys.executable, "-c", _SIGTERM_SCRIPT], cwd=root, capture_output=True, text=True, timeout=60)
    assert "StopRequested" not in proc.stdout
    assert proc.returncode == -signal.SIGTERM, (proc.returncode, proc.stdout, proc.stderr[-2000:])


# -- discrete (MiniGrid) ----------------------------------------------------------------------------
@pytest.mark.parametrize("key", [pygame.K_RETURN, pygame.K_KP_ENTER])
def test_approve_key_does_not_intervene(devices, key):
    human = devices(task=FakeDiscreteTask())
    press(key)
    assert human.act(None, 3, None) == Decision(False, 3)


@pytest.mark.parametrize(
    ("key", "action"),
    [(pygame.K_LEFT, 0), (pygame.K_RIGHT, 1), (pygame.K_UP, 2), (pygame.K_p, 3), (pygame.K_d, 4),
     (pygame.K_t, 5)],
)
def test_action_keys_take_over(devices, key, action):
    human = devices(task=FakeDiscreteTask())
    press(key)
    assert human.act(None, 6, None) == Decision(True, action)


def test_queued_keys_answer_one_step_each_and_other_input_is_ignored(devices):
    human = devices(task=FakeDiscreteTask())
    press(pygame.K_x, pygame.K_UP)
    release(pygame.K_UP)
    press(pygame.K_t, pygame.K_RETURN)
    assert [human.act(None, 1, None) for _ in range(3)] == [Decision(True, 2), Decision(True, 5),
                                                             Decision(False, 1)]
    assert human.steps == 3 and human.takeover_rate == pytest.approx(2 / 3)


def test_discrete_act_blocks_until_a_key_and_never_auto_intervenes(devices):
    human = devices(task=FakeDiscreteTask())
    thread, out = in_thread(lambda: human.act(None, 4, None))
    time.sleep(0.3)
    assert thread.is_alive(), "act returned without any key press"
    press(pygame.K_RETURN)
    thread.join(TIMEOUT)
    assert not thread.is_alive(), "act did not return after the approve key"
    assert out == {"value": Decision(False, 4)}


def test_a_stop_requested_while_act_waits_for_a_key_ends_the_wait_with_that_stop(devices):
    """A signal handler calls request_stop: the wait for a key ends at its next poll with the signal's name."""
    human = devices(task=FakeDiscreteTask())
    thread, out = in_thread(lambda: human.act(None, 4, None))
    time.sleep(0.3)
    assert thread.is_alive(), "act returned without any key press"
    human.request_stop("SIGINT")
    thread.join(TIMEOUT)
    assert not thread.is_alive(), "the wait went on after request_stop"
    assert isinstance(out.get("error"), StopRequested) and out["error"].stopped_by == "SIGINT"
    assert "stopped by SIGINT" in str(out["error"])


class _StoppedWhileRendering(FakeDiscreteTask):
    def render(self) -> np.ndarray:
        raise StopRequested("stopped by SIGTERM", stopped_by="SIGTERM")  # the signal handler's raise


def test_a_stop_raised_during_the_render_is_not_taken_for_a_task_without_frames(devices):
    """The render's ``except Exception`` (a task without rgb frames) once swallowed a signal's stop, and the
    wait for a key that followed never ended (the real-window SIGINT/SIGTERM hang of issue 33)."""
    human = devices(task=FakeDiscreteTask())
    human.task = _StoppedWhileRendering()
    with pytest.raises(StopRequested, match="SIGTERM"):
        human.act(None, 0, None)


@pytest.mark.parametrize("task_cls", [FakeDiscreteTask, FakeContinuousTask])
def test_escape_and_closing_the_window_raise_stop_requested(devices, task_cls):
    human = devices(task=task_cls(), fps=None)
    press(pygame.K_ESCAPE)
    with pytest.raises(StopRequested):
        human.act(None, np.zeros(2) if task_cls is FakeContinuousTask else 0, None)
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    with pytest.raises(StopRequested):
        human.act(None, np.zeros(2) if task_cls is FakeContinuousTask else 0, None)


def test_discrete_pause_ignores_action_keys_until_resumed(devices):
    human = devices(task=FakeDiscreteTask())
    press(pygame.K_F1, pygame.K_UP, pygame.K_F1, pygame.K_RETURN)  # Up arrives while paused
    assert human.act(None, 0, None) == Decision(False, 0)


def test_escape_works_while_paused(devices):
    human = devices(task=FakeDiscreteTask())
    press(pygame.K_PAUSE, pygame.K_ESCAPE)
    with pytest.raises(StopRequested):
        human.act(None, 0, None)


# -- continuous (highway-like) ----------------------------------------------------------------------
def test_steering_with_takeover_key_intervenes_with_the_right_sign(devices):
    human = devices(task=FakeContinuousTask(), fps=None)
    novice = np.array([0.3, -0.2], dtype=np.float32)
    press(pygame.K_RIGHT, pygame.K_LSHIFT)
    d = human.act(None, novice, None)
    assert d.intervene and d.action.shape == (2,) and d.action.dtype == np.float32
    assert d.action[0] > 0 and d.action[1] == 0
    release(pygame.K_RIGHT)
    press(pygame.K_LEFT)
    for _ in range(6):
        d = human.act(None, novice, None)
    assert d.intervene and d.action[0] == pytest.approx(-1.0)


def test_values_ramp_while_held_and_without_takeover_the_keyboard_action_is_still_proposed(devices):
    human = devices(task=FakeContinuousTask(), fps=None, increment=0.25)
    press(pygame.K_RIGHT, pygame.K_UP)  # right + accelerate
    steer = [human.act(None, np.zeros(2), None) for _ in range(5)]
    assert [d.intervene for d in steer] == [False] * 5
    assert [float(d.action[0]) for d in steer] == [0.25, 0.5, 0.75, 1.0, 1.0]
    assert [float(d.action[1]) for d in steer] == [0.25, 0.5, 0.75, 1.0, 1.0]
    release(pygame.K_RIGHT, pygame.K_UP)
    press(pygame.K_DOWN, pygame.K_SPACE)
    d = human.act(None, np.zeros(2), None)
    assert d.intervene and d.action.tolist() == [0.75, 0.75]  # both ramp down by one increment
    release(pygame.K_SPACE)
    assert not human.act(None, np.zeros(2), None).intervene
    human.reset()
    assert human.act(None, np.zeros(2), None).action.tolist() == [0.0, -0.25]  # Down still held
    assert human.takeover_rate == pytest.approx(1 / 8)


def test_continuous_act_does_not_block(devices):
    human = devices(task=FakeContinuousTask(), fps=None)
    start = time.perf_counter()
    decision = human.act(None, np.zeros(2), None)
    assert time.perf_counter() - start < 1.0
    assert decision.intervene is False and decision.action.tolist() == [0.0, 0.0]


def test_fps_paces_continuous_steps(devices):
    human = devices(task=FakeContinuousTask(), fps=40.0)
    start = time.perf_counter()
    for _ in range(5):
        human.act(None, np.zeros(2), None)
    assert time.perf_counter() - start >= 4 / 40 * 0.8


def test_pause_blocks_until_pressed_again(devices):
    human = devices(task=FakeContinuousTask(), fps=None)
    press(pygame.K_F1)
    thread, out = in_thread(lambda: human.act(None, np.zeros(2), None))
    time.sleep(0.3)
    assert thread.is_alive(), "act returned while paused"
    press(pygame.K_F1)
    thread.join(TIMEOUT)
    assert not thread.is_alive(), "act stayed paused after the second press"
    assert out["value"].intervene is False


def test_key_releases_during_pause_are_tracked(devices):
    human = devices(task=FakeContinuousTask(), fps=None)
    press(pygame.K_RIGHT, pygame.K_SPACE, pygame.K_F1)
    release(pygame.K_RIGHT, pygame.K_SPACE)
    press(pygame.K_F1)
    d = human.act(None, np.zeros(2), None)
    assert not d.intervene and d.action.tolist() == [0.0, 0.0]


def test_placeholder_without_rgb_frame(devices):
    human = devices(task=FakeContinuousTask(frame=False), fps=None)
    human.act(None, np.zeros(2), None)
    assert not human.frame_available
    assert any("render_mode='rgb_array'" in line for line in human._hud_lines())


def test_steering_index_puts_steering_second(devices):
    human = devices(task=FakeContinuousTask(), fps=None, steering_index=1)
    press(pygame.K_LEFT)
    assert human.act(None, np.zeros(2), None).action.tolist() == [0.0, -0.25]


# -- gamepad (a stand-in joystick object) -----------------------------------------------------------
def test_gamepad_continuous_sticks_and_takeover_button(devices):
    js = FakeJoystick()
    human = devices(GamepadHuman, task=FakeContinuousTask(), fps=None, joystick=js)
    js.axes[0], js.axes[1] = 0.55, -1.0  # right, stick pushed up
    d = human.act(None, np.zeros(2), None)
    assert not d.intervene and d.action == pytest.approx([0.5, 1.0])
    js.axes[0], js.buttons[5] = 0.05, 1  # inside the dead zone; RB held
    d = human.act(None, np.zeros(2), None)
    assert d.intervene and d.action == pytest.approx([0.0, 1.0])


def test_gamepad_discrete_buttons_and_dpad(devices):
    js = FakeJoystick()
    human = devices(GamepadHuman, task=FakeDiscreteTask(), joystick=js)
    js.hat = (0, 1)
    assert human.act(None, 0, None) == Decision(True, 2)
    js.hat, js.buttons[0] = (0, 0), 1
    assert human.act(None, 6, None) == Decision(False, 6)
    thread, out = in_thread(lambda: human.act(None, 6, None))  # A still held: not a new press
    time.sleep(0.2)
    assert thread.is_alive()
    js.buttons[0], js.buttons[2] = 0, 1
    thread.join(TIMEOUT)
    assert out == {"value": Decision(True, 5)}


# -- end to end -------------------------------------------------------------------------------------
def test_minigrid_end_to_end_through_the_novice_env(devices):
    human = devices()
    env = pvp_hitl.make_novice_env("minigrid-empty", human=human, seed=0, render_mode="rgb_array")
    try:
        env.reset(seed=0)
        pygame.event.clear()
        press(pygame.K_UP, pygame.K_RETURN, pygame.K_t)
        records = [env.step(a)[4] for a in (0, 1, 0)]
        assert [r["intervene"] for r in records] == [True, False, True]
        assert [r["action_behavior"] for r in records] == [2, 1, 5]
        assert [r["action_human"] for r in records] == [2, 1, 5]
        assert [r["takeover_start"] for r in records] == [True, False, True]
        assert human.frame_available and human.takeover_rate == pytest.approx(2 / 3)
        press(pygame.K_ESCAPE)
        with pytest.raises(StopRequested):
            env.step(0)
        assert env.core.t == 3  # the stopped step was never applied
    finally:
        env.close()


def test_keyboard_by_name_in_make_novice_env(devices):
    env = pvp_hitl.make_novice_env("minigrid-empty", human={"kind": "keyboard", "allow_headless": True},
                                   render_mode="rgb_array")
    try:
        assert isinstance(env.human, KeyboardHuman)
        env.reset(seed=1)
        pygame.event.clear()
        press(pygame.K_RETURN)
        assert env.step(2)[4]["intervene"] is False
    finally:
        env.human.close()
        env.close()


def test_highway_end_to_end_through_the_novice_env(devices):
    human = devices(fps=None)
    env = pvp_hitl.make_novice_env("highway", human=human, seed=0, render_mode="rgb_array")
    try:
        env.reset(seed=0)
        pygame.event.clear()
        press(pygame.K_RIGHT, pygame.K_LSHIFT)
        record = env.step(np.zeros(2, dtype=np.float32))[4]
        assert record["intervene"] and record["action_behavior"][0] > 0
        release(pygame.K_LSHIFT)
        record = env.step(np.zeros(2, dtype=np.float32))[4]
        assert not record["intervene"] and record["action_human"][0] > 0
    finally:
        env.close()


def test_the_hud_shows_the_tasks_line_about_the_state(monkeypatch):
    task = FakeContinuousTask()
    human = KeyboardHuman(task, fps=None, countdown=0, allow_headless=True)
    human.reset()
    human.act(None, np.zeros(2, dtype=np.float32), 23.5)
    assert "speed 23.5 m/s" in human._hud_lines()[0]
    human.close()


def test_the_hud_names_a_discrete_proposal_by_the_tasks_declared_action_names(devices):
    from pvp_hitl.tasks.minigrid import ACTION_NAMES, MiniGridTask

    named = FakeDiscreteTask()
    named.action_names = MiniGridTask.action_names
    human = devices(task=named, fps=None)
    human._novice_action = 2
    assert ACTION_NAMES[2] == "forward" and "novice proposes: forward (2)" in human._hud_lines()[1]
    human = devices(task=FakeDiscreteTask(), fps=None)  # declares no names: the index alone
    human._novice_action = 2
    assert "novice proposes: 2 " in human._hud_lines()[1]


# -- one key map, the HUD, the stops, pacing (issue #33) ---------------------------------------------
def test_one_key_map_a_key_means_one_thing_or_nothing_on_every_task():
    from human_models.devices import keyboard
    from human_models.devices.base import PAUSE_AT_END_KEYS, PAUSE_KEYS

    continuous_only = keyboard.TAKEOVER_KEYS | keyboard.THROTTLE_DOWN_KEYS
    arrows = keyboard.STEER_LEFT_KEYS | keyboard.STEER_RIGHT_KEYS | keyboard.THROTTLE_UP_KEYS
    assert not set(keyboard.DISCRETE_KEYS) & continuous_only  # no MiniGrid key drives on highway
    assert set(keyboard.DISCRETE_KEYS) & arrows == arrows  # the arrows move the agent on both
    control = PAUSE_KEYS | PAUSE_AT_END_KEYS | {pygame.K_ESCAPE}
    assert not control & (set(keyboard.DISCRETE_KEYS) | continuous_only | arrows)


def test_p_picks_up_on_minigrid(devices):
    human = devices(task=FakeDiscreteTask())
    press(pygame.K_p)
    assert human.act(None, 0, None) == Decision(True, 3)


def _after(seconds, *keys):
    """Post key presses from a timer thread (events only: drawing stays in the test's thread)."""
    timer = threading.Timer(seconds, press, keys)
    timer.start()
    return timer


def test_p_is_no_pause_on_highway(devices):
    human = devices(task=FakeContinuousTask(), fps=None)
    press(pygame.K_p)
    timer = _after(1.0, pygame.K_F1)  # would end a pause
    start = time.perf_counter()
    assert human.act(None, np.zeros(2), None).intervene is False
    assert time.perf_counter() - start < 0.9
    timer.join()


def test_the_hud_fits_the_720_pixel_window_and_names_the_keys(devices):
    from human_models.devices.window import HUD_LINES, WIDTH, wrap

    for task in (FakeDiscreteTask(), FakeContinuousTask()):
        human = devices(task=task, fps=None)
        human._state_line = "speed 29.9 m/s (108 km/h)"  # highway's line
        human.episode, human.steps, human._ep_steps, human._pause_at_end = 1234, 123456, 12345, True
        human._novice_action = 0 if task.discrete else np.zeros(2)
        rows = [row for line in human._hud_lines() for row in wrap(human.window.font, line, WIDTH - 16)]
        assert len(rows) <= HUD_LINES and all(human.window.font.size(r)[0] <= WIDTH - 16 for r in rows)
        assert "Esc stop" in " ".join(rows) and "F1/Pause pause" in " ".join(rows)


def test_a_stop_says_how_esc_and_the_close_button_differ(devices):
    human = devices(task=FakeDiscreteTask())
    press(pygame.K_ESCAPE)
    with pytest.raises(StopRequested) as esc:
        human.act(None, 0, None)
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    with pytest.raises(StopRequested) as closed:
        human.act(None, 0, None)
    assert (esc.value.stopped_by, closed.value.stopped_by) == ("human", "window_closed")


def test_a_lost_display_raises_display_lost_at_the_next_act(devices, monkeypatch):
    from human_models.devices import x11

    human = devices(task=FakeDiscreteTask())
    monkeypatch.setitem(x11._state, "lost", x11.DISPLAY_LOST)
    monkeypatch.setattr(human.window, "watched", True)
    human.idle()  # never raises: the next act() does
    with pytest.raises(StopRequested) as stop:
        human.act(None, 0, None)
    assert stop.value.stopped_by == "display_lost"


def test_esc_while_an_episode_end_is_shown_is_raised_by_the_next_act(devices):
    human = devices(task=FakeContinuousTask(), fps=None, end_hold=0.2)
    press(pygame.K_ESCAPE)
    start = time.perf_counter()
    human.episode_end({"cost": 1.0, "success": False, "truncated": False})  # returns: shows, then keeps the stop
    assert time.perf_counter() - start < TIMEOUT
    with pytest.raises(StopRequested):
        human.act(None, np.zeros(2), None)


def test_f2_pauses_at_the_episode_end_until_f1(devices):
    human = devices(task=FakeContinuousTask(), fps=None)
    press(pygame.K_F2)
    human.act(None, np.zeros(2), None)
    assert human._pause_at_end
    timer = _after(0.4, pygame.K_F1)
    start = time.perf_counter()
    human.episode_end({"success": True})
    assert time.perf_counter() - start >= 0.35 and not human._pause_at_end  # paused until F1
    timer.join()
    start = time.perf_counter()
    human.episode_end({"success": True})  # once only
    assert time.perf_counter() - start < 0.3


def test_the_countdown_holds_the_first_step_of_each_continuous_episode(devices):
    human = devices(task=FakeContinuousTask(), fps=None, countdown=0.3)
    for _ in range(2):
        human.reset()
        start = time.perf_counter()
        human.act(None, np.zeros(2), None)
        assert time.perf_counter() - start >= 0.25
        start = time.perf_counter()
        human.act(None, np.zeros(2), None)
        assert time.perf_counter() - start < 0.25


def test_idle_redraws_at_its_own_rate_and_leaves_the_keys_to_act(devices):
    from human_models.devices.base import IDLE_HZ

    human = devices(task=FakeDiscreteTask())
    press(pygame.K_RETURN)
    human.act(None, 1, None)
    press(pygame.K_UP)  # pressed while the novice learns
    drawn = len(human.window.frame_times)
    start = time.perf_counter()
    while time.perf_counter() - start < 0.3:
        human.idle()
    frames = len(human.window.frame_times) - drawn
    assert 2 <= frames <= 0.3 * IDLE_HZ + 2
    assert "learning" in human._hud_lines()[1]
    assert human.act(None, 1, None) == Decision(True, 2)  # the key answers the next step


@pytest.mark.parametrize("pose", [None, (0.5, 0.5, 0.0)], ids=["no pose", "pose"])
def test_the_novice_proposal_is_drawn_where_the_task_puts_the_agent(devices, pose):
    from human_models.devices.window import NOVICE

    task = FakeDiscreteTask()
    task.screen_pose = lambda state: pose
    human = devices(task=task)
    press(pygame.K_RETURN)
    human.act(None, 2, "a state")
    pixels = pygame.surfarray.array3d(human.window.screen).swapaxes(0, 1)
    drawn = bool(np.all(pixels[:420] == NOVICE, axis=-1).any())
    assert drawn == (pose is not None)


# -- the window during an evaluation in the training process ------------------------------------
def _evaluate(human, actions: int = 1) -> int:
    """``actions`` evaluation actions' ticks (``idle(evaluating=True)``), then more until a frame is drawn;
    returns how many frames were drawn."""
    drawn = len(human.window.frame_times)
    deadline = time.monotonic() + TIMEOUT  # a guard against a hang, not a timing assertion
    for _ in range(actions):
        human.idle(evaluating=True)
    while len(human.window.frame_times) == drawn and time.monotonic() < deadline:
        human.idle(evaluating=True)
    return len(human.window.frame_times) - drawn


def test_an_evaluation_redraws_the_window_says_so_and_no_key_answers_the_next_step(devices):
    from human_models.devices.window import FRAME_H, HIGHLIGHT

    human = devices(task=FakeDiscreteTask())
    press(pygame.K_RETURN)
    human.act(None, 1, None)
    press(pygame.K_LEFT, pygame.K_t)  # pressed during the evaluation: not the next step's answer
    assert _evaluate(human, actions=3) == 1
    assert human.phase == "evaluating" and human.evaluation_steps >= 3
    assert "evaluating the novice alone" in human._hud_lines()[1]
    pixels = pygame.surfarray.array3d(human.window.screen).swapaxes(0, 1)
    assert np.all(pixels[:FRAME_H] == HIGHLIGHT, axis=-1).any()  # the EVALUATING banner on the (black) frame
    press(pygame.K_RETURN)
    assert human.act(None, 1, None) == Decision(False, 1)  # Left and T were dropped: Enter answers
    assert human.phase == "act" and "novice proposes" in human._hud_lines()[1]


@pytest.mark.parametrize("stop, stopped_by", [(pygame.KEYDOWN, "human"), (pygame.QUIT, "window_closed")],
                         ids=["Esc", "close button"])
def test_a_stop_during_an_evaluation_lets_it_finish_redrawing_and_stops_at_the_next_act(devices, stop, stopped_by):
    human = devices(task=FakeDiscreteTask())
    press(pygame.K_RETURN)
    human.act(None, 1, None)
    pygame.event.post(pygame.event.Event(stop, key=pygame.K_ESCAPE))
    assert _evaluate(human) == 1  # no raise: the evaluation goes on
    assert "the run stops after it" in human._hud_lines()[1]
    assert _evaluate(human) == 1  # and the window still redraws
    press(pygame.K_RETURN)  # an answer waiting: the stop comes first
    with pytest.raises(StopRequested) as raised:
        human.act(None, 1, None)
    assert raised.value.stopped_by == stopped_by
    assert human.act(None, 1, None) == Decision(False, 1)  # once only


def test_f1_during_an_evaluation_pauses_at_the_next_act(devices):
    human = devices(task=FakeContinuousTask(), fps=None)
    human.act(None, np.zeros(2), None)
    press(pygame.K_F1)
    _evaluate(human)
    assert "F1: the run pauses after it" in human._hud_lines()[1]
    paused = []
    original = human._pause
    human._pause = lambda: (paused.append(human.phase), original())[0]
    press(pygame.K_F1)  # resumes the pause the next act enters
    human.act(None, np.zeros(2), None)
    assert paused == ["act"] and not human._paused


def test_a_lost_display_during_an_evaluation_stops_the_redraws_and_the_next_act(devices, monkeypatch):
    from human_models.devices import x11

    human = devices(task=FakeDiscreteTask())
    monkeypatch.setitem(x11._state, "lost", x11.DISPLAY_LOST)
    monkeypatch.setattr(human.window, "watched", True)
    human.idle(evaluating=True)  # never raises
    drawn = len(human.window.frame_times)
    human.idle(evaluating=True)
    assert len(human.window.frame_times) == drawn  # nothing drawn on a lost display
    with pytest.raises(StopRequested) as stop:
        human.act(None, 0, None)
    assert stop.value.stopped_by == "display_lost"
