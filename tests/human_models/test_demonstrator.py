"""Demonstrators (human_models/demonstrator.py): the warm start's demonstrator, then the human."""

from human_models import Decision, HumanBase, WarmStartHuman


class Scripted(HumanBase):
    """Intervenes (or not) with its own tag as the action; counts its steps (its random state)."""

    def __init__(self, tag: str, intervene: bool) -> None:
        self.tag, self.intervene, self.steps, self.seeds, self.events = tag, intervene, 0, [], []

    def reset(self, *, seed=None):
        self.seeds.append(seed)

    def act(self, observation, novice_action, state):
        self.steps += 1
        return Decision(self.intervene, f"{self.tag}{self.steps}")

    def bind(self, task):
        self.events.append("bind")

    def close(self):
        self.events.append("close")

    def get_rng_state(self):
        return {"steps": self.steps}

    def set_rng_state(self, state):
        self.steps = state["steps"]


def test_the_warm_start_demonstrates_for_its_steps_then_hands_over_to_the_human():
    human, demo = Scripted("h", False), Scripted("d", True)
    warm = WarmStartHuman(human, demo, warmup_steps=2)
    warm.bind("task")
    warm.reset(seed=7)
    assert [warm.act(None, 0, None) for _ in range(4)] == [
        Decision(True, "d1"), Decision(True, "d2"), Decision(False, "h1"), Decision(False, "h2")]
    warm.close()
    assert human.seeds == demo.seeds == [7] and human.events == ["bind", "close"] and demo.events == []


def test_the_warm_starts_random_state_holds_the_step_count_and_both_humans():
    warm = WarmStartHuman(Scripted("h", False), Scripted("d", True), warmup_steps=2)
    for _ in range(3):
        warm.act(None, 0, None)
    state = warm.get_rng_state()
    assert state == {"steps": 3, "human": {"steps": 1}, "demonstrator": {"steps": 2}}
    again = WarmStartHuman(Scripted("h", False), Scripted("d", True), warmup_steps=2)
    again.set_rng_state(state)
    assert again.act(None, 0, None) == warm.act(None, 0, None) == Decision(False, "h2")
