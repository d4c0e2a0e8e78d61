"""The learning part of a step (pvp_hitl/run/updates.py), the same for one run and for a group: each run's
updates on fresh batches of its own, in a single run's order, and a run without a batch stops updating."""

from types import SimpleNamespace

from pvp_hitl.run.updates import learn


class _Sampler:
    def __init__(self, name, log, batches):
        self.name, self.log, self.batches = name, log, batches

    def sample(self, n, generator):
        self.log.append(("sample", self.name))
        return self.batches.pop(0) if self.batches else None


def _run(name, log, updates, batches):
    learner = SimpleNamespace(updates_at=lambda step: updates, generator=None)
    record = SimpleNamespace(log_terms=lambda terms: log.append(("terms", name)))
    return SimpleNamespace(cfg=SimpleNamespace(learner=SimpleNamespace(batch_size=4)), learner=learner,
                           sampler=_Sampler(name, log, batches), record=record, counters={"step": 10})


def test_a_group_samples_every_run_before_each_stacked_update_and_drops_a_run_out_of_batches():
    log, ended = [], []
    runs = [_run("a", log, 3, ["a1", "a2", "a3"]), _run("b", log, 3, ["b1"]), _run("c", log, 0, ["c1"])]

    def update(batches):
        log.append(("update", tuple(batches)))
        return [None if b is None else {"loss": b} for b in batches]

    learn(runs, [0, 1, 2], update, ended.append)
    assert log == [("sample", "a"), ("sample", "b"), ("update", ("a1", "b1", None)), ("terms", "a"), ("terms", "b"),
                   ("sample", "a"), ("sample", "b"), ("update", ("a2", None, None)), ("terms", "a"),
                   ("sample", "a"), ("update", ("a3", None, None)), ("terms", "a")]
    assert ended == [[0, 1]]  # c has no update at this step; b's buffers ran dry after one


def test_one_run_stops_at_its_first_missing_batch_and_then_ends_the_step_without_updates():
    log, ended = [], []
    run = _run("a", log, 5, [])
    learn([run], [0], lambda batches: [{"x": batches[0]}], ended.append)
    assert log == [("sample", "a")] and ended == [[]]
