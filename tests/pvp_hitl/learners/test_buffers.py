"""ReplayBuffer, BalancedSampler, buffer_factory and Batch against a naive reference buffer.

The reference is a Python list of transition dicts (one per ring slot, overwritten in ring order);
every comparison is bitwise (``tobytes``), so the shared observation store must give back exactly
what went in, signed zeros and NaN payloads included.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

from pvp_hitl.learners.buffers import BalancedSampler, Batch, ReplayBuffer, buffer_factory

FIELDS = ("obs", "next_obs", "action_novice", "action_human", "action", "reward", "done", "intervene",
          "takeover_start")
ACTION_FIELDS = ("action_novice", "action_human", "action")
SCALAR_FIELDS = ("reward", "done", "intervene", "takeover_start")

# obs kind -> (shape, numpy dtype, torch dtype); action kind -> the same
OBS = {"minigrid": ((7, 7, 3), np.uint8, torch.uint8), "vector": ((5,), np.float32, torch.float32)}
ACT = {"discrete": ((), np.int64, torch.int64), "continuous": ((2,), np.float32, torch.float32)}


# -- the reference ----------------------------------------------------------------------------------
class RefBuffer:
    """A list of transitions indexed by ring slot; the oldest slot is overwritten when full."""

    def __init__(self, capacity: int) -> None:
        self.capacity, self.slots, self.pos = capacity, [], 0

    @property
    def size(self) -> int:
        return len(self.slots)

    def add(self, tr: dict) -> None:
        if len(self.slots) < self.capacity:
            self.slots.append(tr)
        else:
            self.slots[self.pos] = tr
        self.pos = (self.pos + 1) % self.capacity

    def rows(self, idx) -> list[dict]:
        return [self.slots[int(i)] for i in idx]

    def recent(self, n: int) -> list[dict]:
        n = min(n, self.size)
        return self.rows([(self.pos - n + k) % self.capacity for k in range(n)])

    def sample(self, n: int, g: torch.Generator) -> list[dict]:
        return self.rows(torch.randint(0, self.size, (n,), generator=g))


class RefSampler:
    def __init__(self, capacity: int, *, balanced: bool = True, use_novice: bool = True) -> None:
        self.balanced, self.use_novice = balanced and use_novice, use_novice
        self.human = RefBuffer(capacity)
        self.novice = RefBuffer(capacity) if self.balanced else self.human

    def add(self, tr: dict) -> None:
        if tr["intervene"]:
            self.human.add(tr)
        elif self.use_novice:
            self.novice.add(tr)

    def sample(self, n: int, g: torch.Generator) -> list[dict] | None:
        half = n // 2
        if not self.balanced:
            return self.human.sample(n, g) if self.human.size >= half else None
        h_ok, n_ok = self.human.size >= half, self.novice.size >= half
        if h_ok and n_ok:  # novice rows first (drawn first), then human rows
            novice = self.novice.sample(n - half, g)
            return novice + self.human.sample(half, g)
        if h_ok:
            return self.human.sample(n, g)
        if n_ok:
            return self.novice.sample(n, g)
        return None


# -- helpers --------------------------------------------------------------------------------------
def canonical(raw: dict, obs_kind: str, act_kind: str) -> dict:
    """What the buffer must give back for ``raw``: arrays of the buffer's dtypes, scalars as float32."""
    _, odt, _ = OBS[obs_kind]
    ashape, adt, _ = ACT[act_kind]
    out = {k: np.array(raw[k], dtype=odt) for k in ("obs", "next_obs")}
    out.update({k: np.array(raw[k], dtype=adt).reshape(ashape) for k in ACTION_FIELDS})
    out.update({k: np.float32(raw[k]) for k in SCALAR_FIELDS})
    return out


def expected_shape(name: str, obs_kind: str, act_kind: str) -> tuple[tuple[int, ...], torch.dtype]:
    if name in ("obs", "next_obs"):
        return OBS[obs_kind][0], OBS[obs_kind][2]
    if name in ACTION_FIELDS:
        return ACT[act_kind][0], ACT[act_kind][2]
    return (), torch.float32


def assert_rows(got: dict | Batch, rows: list[dict], obs_kind: str, act_kind: str, what: str = "") -> None:
    """Every field of ``got`` (a Batch or a state dict) equals the stacked reference rows, bit for bit."""
    for name in FIELDS:
        tensor = getattr(got, name) if isinstance(got, Batch) else got[name]
        shape, dtype = expected_shape(name, obs_kind, act_kind)
        assert tensor.dtype == dtype, (what, name)
        assert tuple(tensor.shape) == (len(rows), *shape), (what, name)
        want = np.stack([r[name] for r in rows]) if rows else np.empty((0, *shape), dtype=tensor.numpy().dtype)
        assert tensor.contiguous().numpy().tobytes() == want.tobytes(), f"{what}: field {name} differs"


def make_buffer(capacity: int, obs_kind: str, act_kind: str) -> ReplayBuffer:
    oshape, _, odt = OBS[obs_kind]
    ashape, _, adt = ACT[act_kind]
    return ReplayBuffer(capacity, oshape, odt, ashape, adt)


def stream(seed: int, n: int, obs_kind: str, act_kind: str, *, p_switch: float = 0.4, chain: bool = True):
    """``n`` raw transitions: episodes of 1-5 steps, s_{t+1} = s'_t inside an episode (if ``chain``),
    interventions switching on and off, vector observations with many signed zeros; some episodes
    start from the previous s' exactly, some from it with the signs of its zeros flipped."""
    rng = np.random.default_rng(seed)
    shape, odt, _ = OBS[obs_kind]

    def new_obs():
        if odt == np.uint8:
            return rng.integers(0, 11, shape, dtype=np.uint8)
        x = rng.standard_normal(shape).astype(np.float32)
        x[rng.random(shape) < 0.4] = 0.0
        return np.where(rng.random(shape) < 0.5, x, -x).astype(np.float32)  # zeros of both signs

    def new_action():
        if act_kind == "discrete":
            return np.int64(rng.integers(7))
        return rng.uniform(-1, 1, 2).astype(np.float32)

    s, left, intervening, prev = new_obs(), int(rng.integers(1, 6)), False, False
    for _ in range(n):
        if rng.random() < p_switch:
            intervening = not intervening
        nxt = new_obs()
        left -= 1
        a_n, a_h = new_action(), new_action()
        yield dict(obs=s, next_obs=nxt, action_novice=a_n, action_human=a_h, action=a_h if intervening else a_n,
                   reward=float(rng.standard_normal()), done=left == 0 and bool(rng.random() < 0.5),
                   intervene=intervening, takeover_start=intervening and not prev)
        prev = intervening
        if left == 0:  # a new episode
            left, prev, u = int(rng.integers(1, 6)), False, rng.random()
            if u < 0.2:
                s = nxt.copy()  # starts exactly where the last one ended (bitwise equal: may share)
            elif u < 0.4 and odt == np.float32:
                s = np.where(nxt == 0, -nxt, nxt).astype(np.float32)  # equal by value, not by bits
            else:
                s = new_obs()
        else:
            s = nxt if chain else new_obs()


KINDS = [("minigrid", "discrete"), ("vector", "continuous"), ("vector", "discrete"), ("minigrid", "continuous")]


# -- ReplayBuffer -------------------------------------------------------------------------------------
@pytest.mark.parametrize("chain", [True, False])
@pytest.mark.parametrize("obs_kind, act_kind", KINDS)
def test_contents_and_recent_match_the_reference_through_wraparound(obs_kind, act_kind, chain):
    capacity = 7
    buf, ref = make_buffer(capacity, obs_kind, act_kind), RefBuffer(capacity)
    for step, raw in enumerate(stream(1, 32, obs_kind, act_kind, chain=chain)):
        buf.add(**raw)
        ref.add(canonical(raw, obs_kind, act_kind))
        assert (buf.size, buf.pos) == (ref.size, ref.pos)
        state = buf.state_dict()
        assert (state["size"], state["pos"]) == (ref.size, ref.pos)
        assert_rows(state, ref.slots, obs_kind, act_kind, f"state_dict after {step + 1} adds")
        for name in (*ACTION_FIELDS, *SCALAR_FIELDS):  # the public per-field views, by slot
            want = np.stack([r[name] for r in ref.slots])
            assert buf.data[name][:buf.size].contiguous().numpy().tobytes() == want.tobytes(), name
        for n in (1, 3, capacity, capacity + 5):
            assert_rows(buf.recent(n), ref.recent(n), obs_kind, act_kind, f"recent({n}) after {step + 1} adds")


@pytest.mark.parametrize("obs_kind, act_kind", KINDS)
def test_sample_returns_the_reference_rows_at_the_drawn_indices(obs_kind, act_kind):
    buf, ref = make_buffer(6, obs_kind, act_kind), RefBuffer(6)
    for step, raw in enumerate(stream(2, 30, obs_kind, act_kind)):
        buf.add(**raw)
        ref.add(canonical(raw, obs_kind, act_kind))
        g, g_ref = torch.Generator().manual_seed(step), torch.Generator().manual_seed(step)
        for n in (1, 5, 16):
            assert_rows(buf.sample(n, g), ref.sample(n, g_ref), obs_kind, act_kind, f"sample({n}) at step {step}")
        assert torch.equal(g.get_state(), g_ref.get_state())  # one randint per sample, nothing else drawn


def test_capacity_one_keeps_only_the_newest_transition():
    buf, ref = make_buffer(1, "vector", "continuous"), RefBuffer(1)
    for raw in stream(3, 12, "vector", "continuous"):
        buf.add(**raw)
        ref.add(canonical(raw, "vector", "continuous"))
        assert_rows(buf.state_dict(), ref.slots, "vector", "continuous")
        assert_rows(buf.sample(3, torch.Generator().manual_seed(0)), ref.slots * 3, "vector", "continuous")


@pytest.mark.parametrize("capacity", [0, -3])
def test_non_positive_capacity_is_refused(capacity):
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(capacity, (3,), torch.float32, (), torch.int64)


def _transition(obs, next_obs, **kw) -> dict:
    base = dict(action_novice=0, action_human=1, action=0, reward=0.5, done=False, intervene=False,
                takeover_start=False)
    return dict(obs=np.asarray(obs, np.float32), next_obs=np.asarray(next_obs, np.float32), **{**base, **kw})


def _bits(t: torch.Tensor) -> list[int]:
    return t.contiguous().view(torch.int32).reshape(-1).tolist()


NAN_A = np.array([0x7FC00001], np.uint32).view(np.float32)[0]
NAN_B = np.array([0x7FC00002], np.uint32).view(np.float32)[0]


@pytest.mark.parametrize("first, second", [(0.0, -0.0), (-0.0, 0.0), (NAN_A, NAN_B)])
def test_an_obs_equal_by_value_but_not_by_bits_to_the_previous_next_obs_is_not_merged(first, second):
    """s'_0 holds ``first``, s_1 holds ``second`` (== by value for the zeros, different bits)."""
    s1 = np.array([second, 1.0], np.float32)
    trs = [_transition([2.0, 2.0], [first, 1.0]), _transition(s1, [3.0, 3.0]),
           _transition([3.0, 3.0], [4.0, 4.0])]
    buf = ReplayBuffer(4, (2,), torch.float32, (), torch.int64)
    for tr in trs:
        buf.add(**tr)
    fresh = ReplayBuffer(4, (2,), torch.float32, (), torch.int64)
    fresh.load_state_dict(buf.state_dict())
    for b in (buf, fresh):
        state = b.state_dict()
        for k, tr in enumerate(trs):
            assert _bits(state["obs"][k]) == _bits(torch.from_numpy(tr["obs"])), k
            assert _bits(state["next_obs"][k]) == _bits(torch.from_numpy(tr["next_obs"])), k
        batch = b.recent(3)
        assert _bits(batch.next_obs[0]) == _bits(torch.tensor([first, 1.0]))
        assert _bits(batch.obs[1]) == _bits(torch.tensor([second, 1.0]))


def test_wrong_shapes_in_a_loaded_state_name_the_field():
    buf = make_buffer(4, "vector", "continuous")
    for raw in stream(4, 3, "vector", "continuous"):
        buf.add(**raw)
    good = buf.state_dict()
    bad_shapes = {"obs": (3, 6), "next_obs": (3, 5, 1), "action_novice": (3, 3), "action_human": (3,),
                  "action": (3, 2, 2), "reward": (3, 1), "done": (3, 2), "intervene": (3, 1),
                  "takeover_start": (3, 4)}
    assert set(bad_shapes) == set(FIELDS)
    for name, shape in bad_shapes.items():
        state = {**good, name: torch.zeros(shape)}
        with pytest.raises(ValueError, match=f"'{name}'"):
            make_buffer(4, "vector", "continuous").load_state_dict(state)
    with pytest.raises(ValueError, match="capacity"):
        make_buffer(2, "vector", "continuous").load_state_dict(good)  # 3 transitions > capacity 2


def _assert_same_fields(a, b, where: str) -> None:
    """Two Batches (or two buffer state dicts) hold the same fields, bit for bit."""
    for name in FIELDS:
        ta, tb = (getattr(a, name), getattr(b, name)) if isinstance(a, Batch) else (a[name], b[name])
        assert (ta.dtype, ta.shape) == (tb.dtype, tb.shape), f"{where}: {name}"
        assert ta.contiguous().numpy().tobytes() == tb.contiguous().numpy().tobytes(), f"{where}: {name}"


def _assert_same_future(a, b, raws, *, sampler: bool) -> None:
    """Add ``raws`` to both ``a`` and ``b`` and check every observable output stays identical."""

    def check(where):
        sa, sb = a.state_dict(), b.state_dict()
        assert set(sa) == set(sb)
        for xa, xb in ((sa[p], sb[p]) for p in sa) if sampler else [(sa, sb)]:
            assert (xa["size"], xa["pos"]) == (xb["size"], xb["pos"]), where
            _assert_same_fields(xa, xb, where)
        for seed in range(2 if a.size else 0):  # an empty ReplayBuffer cannot be sampled
            ga, gb = torch.Generator().manual_seed(seed), torch.Generator().manual_seed(seed)
            for n in (2, 5, 8):
                ba, bb = a.sample(n, ga), b.sample(n, gb)
                assert (ba is None) == (bb is None), where
                if ba is not None:
                    _assert_same_fields(ba, bb, f"{where}: sample({n})")
        if not sampler:
            for n in (1, 4, 20):
                _assert_same_fields(a.recent(n), b.recent(n), f"{where}: recent({n})")

    check("just after loading")
    for step, raw in enumerate(raws):
        a.add(**raw)
        b.add(**raw)
        check(f"{step + 1} adds after loading")


@pytest.mark.parametrize("n_before", [0, 4, 6, 13])  # empty, partial, exactly full, wrapped
@pytest.mark.parametrize("obs_kind, act_kind", [("minigrid", "discrete"), ("vector", "continuous")])
def test_a_loaded_buffer_behaves_like_the_original_continued(obs_kind, act_kind, n_before):
    raws = list(stream(5, n_before + 15, obs_kind, act_kind))  # the stream continues mid-episode
    original = make_buffer(6, obs_kind, act_kind)
    used = make_buffer(6, obs_kind, act_kind)  # loading replaces whatever a buffer held
    for raw in stream(6, 9, obs_kind, act_kind):
        used.add(**raw)
    for raw in raws[:n_before]:
        original.add(**raw)
    state = original.state_dict()
    for target in (make_buffer(6, obs_kind, act_kind), used):
        target.load_state_dict(state)
        clone = make_buffer(6, obs_kind, act_kind)
        clone.load_state_dict(state)
        _assert_same_future(clone, target, raws[n_before:], sampler=False)
    fresh = make_buffer(6, obs_kind, act_kind)
    fresh.load_state_dict(state)
    _assert_same_future(original, fresh, raws[n_before:], sampler=False)


# -- BalancedSampler ------------------------------------------------------------------------------------
def _pair(capacity, obs_kind, act_kind, **kw):
    return (BalancedSampler(lambda: make_buffer(capacity, obs_kind, act_kind), **kw),
            RefSampler(capacity, **kw))


def _check_sampler(s: BalancedSampler, ref: RefSampler, obs_kind, act_kind, where: str) -> None:
    state = s.state_dict()
    parts = {"human": ref.human, "novice": ref.novice} if ref.balanced else {"human": ref.human}
    assert set(state) == set(parts), where
    for part, rb in parts.items():
        assert (state[part]["size"], state[part]["pos"]) == (rb.size, rb.pos), (where, part)
        assert_rows(state[part], rb.slots, obs_kind, act_kind, f"{where}: {part} buffer")
    assert s.size == ref.human.size + (ref.novice.size if ref.balanced else 0)
    for seed in range(2):
        g, g_ref = torch.Generator().manual_seed(seed), torch.Generator().manual_seed(seed)
        for n in (2, 5, 8, 12):
            got, want = s.sample(n, g), ref.sample(n, g_ref)
            assert (got is None) == (want is None), (where, n)
            if want is not None:
                assert_rows(got, want, obs_kind, act_kind, f"{where}: sample({n})")
        assert torch.equal(g.get_state(), g_ref.get_state())


@pytest.mark.parametrize("mode", [{}, {"balanced": False}, {"use_novice": False}])
@pytest.mark.parametrize("obs_kind, act_kind", [("minigrid", "discrete"), ("vector", "continuous")])
def test_sampler_contents_and_batches_match_the_reference(obs_kind, act_kind, mode):
    """Transitions alternate between the two buffers (p_switch 0.7): each buffer's chains keep breaking."""
    s, ref = _pair(5, obs_kind, act_kind, **mode)
    for step, raw in enumerate(stream(7, 40, obs_kind, act_kind, p_switch=0.7)):
        s.add(**raw)
        ref.add(canonical(raw, obs_kind, act_kind))
        _check_sampler(s, ref, obs_kind, act_kind, f"after {step + 1} adds")


def _fill(s: BalancedSampler, ref: RefSampler, n_human: int, n_novice: int, seed: int = 0) -> None:
    raws = [r for r in stream(seed, 200, "vector", "discrete", p_switch=0.5)]
    human = [r for r in raws if r["intervene"]][:n_human]
    novice = [r for r in raws if not r["intervene"]][:n_novice]
    assert len(human) == n_human and len(novice) == n_novice
    for raw in human + novice:
        s.add(**raw)
        ref.add(canonical(raw, "vector", "discrete"))


@pytest.mark.parametrize("n_human, n_novice, source", [
    (4, 4, "both"), (9, 5, "both"), (3, 10, "novice"), (0, 4, "novice"), (10, 3, "human"), (4, 0, "human"),
    (3, 3, None), (0, 0, None),
])
def test_balanced_batches_split_n_over_2_and_fall_back_to_one_buffer(n_human, n_novice, source):
    s, ref = _pair(20, "vector", "discrete")
    _fill(s, ref, n_human, n_novice)
    n = 8
    g = torch.Generator().manual_seed(11)
    batch = s.sample(n, g)
    if source is None:
        assert batch is None
        return
    assert len(batch) == n
    g_ref = torch.Generator().manual_seed(11)
    assert_rows(batch, ref.sample(n, g_ref), "vector", "discrete")
    intervene = batch.intervene.tolist()
    if source == "both":  # novice rows first, then human rows
        assert intervene == [0.0] * 4 + [1.0] * 4
    else:
        assert intervene == [1.0 if source == "human" else 0.0] * n


def test_odd_batch_sizes_give_the_extra_row_to_the_novice_half():
    s, ref = _pair(20, "vector", "discrete")
    _fill(s, ref, 6, 6)
    batch = s.sample(7, torch.Generator().manual_seed(0))
    assert batch.intervene.tolist() == [0.0] * 4 + [1.0] * 3
    assert_rows(batch, ref.sample(7, torch.Generator().manual_seed(0)), "vector", "discrete")


def test_unbalanced_sampling_is_uniform_over_one_buffer_holding_every_step():
    s, ref = _pair(20, "vector", "discrete", balanced=False)
    assert s.novice is s.human
    _fill(s, ref, 2, 1)
    assert s.size == 3 and s.human.size == 3
    assert s.sample(8, torch.Generator()) is None  # 3 < 8 // 2
    _fill(s, ref, 1, 0, seed=1)
    batch = s.sample(8, torch.Generator().manual_seed(3))
    assert_rows(batch, ref.sample(8, torch.Generator().manual_seed(3)), "vector", "discrete")
    assert set(batch.intervene.tolist()) == {0.0, 1.0}


def test_without_novice_data_only_takeover_steps_are_kept():
    s, ref = _pair(20, "vector", "discrete", use_novice=False)
    assert not s.balanced and s.novice is s.human
    _fill(s, ref, 5, 7)
    assert s.size == 5 and set(s.state_dict()) == {"human"}
    batch = s.sample(6, torch.Generator().manual_seed(2))
    assert batch.intervene.tolist() == [1.0] * 6
    assert_rows(batch, ref.sample(6, torch.Generator().manual_seed(2)), "vector", "discrete")


@pytest.mark.parametrize("mode", [{}, {"balanced": False}, {"use_novice": False}])
@pytest.mark.parametrize("n_before", [3, 17])
def test_a_loaded_sampler_behaves_like_the_original_continued(mode, n_before):
    raws = list(stream(8, n_before + 12, "minigrid", "discrete", p_switch=0.5))
    original = BalancedSampler(lambda: make_buffer(5, "minigrid", "discrete"), **mode)
    for raw in raws[:n_before]:
        original.add(**raw)
    fresh = BalancedSampler(lambda: make_buffer(5, "minigrid", "discrete"), **mode)
    fresh.load_state_dict(original.state_dict())
    _assert_same_future(original, fresh, raws[n_before:], sampler=True)


@pytest.mark.parametrize("mode", [{}, {"balanced": False}])
def test_a_batch_of_one_from_empty_buffers_is_none(mode):
    s = BalancedSampler(lambda: make_buffer(4, "vector", "discrete"), **mode)
    assert s.sample(1, torch.Generator()) is None


# -- buffer_factory and Batch ------------------------------------------------------------------------
def test_buffer_factory_matches_the_spaces_and_makes_fresh_buffers():
    minigrid = buffer_factory(9, gym.spaces.Box(0, 255, (7, 7, 3), np.uint8), gym.spaces.Discrete(7))
    a, b = minigrid(), minigrid()
    assert a is not b
    assert (a.capacity, a.obs_shape, a.obs_dtype) == (9, (7, 7, 3), torch.uint8)
    assert a.data["action"].dtype == torch.int64 and a.data["action"].shape == (9,)
    highway = buffer_factory(3, gym.spaces.Box(-1, 1, (25,), np.float32), gym.spaces.Box(-1, 1, (2,), np.float32))()
    assert (highway.obs_shape, highway.obs_dtype) == ((25,), torch.float32)
    assert highway.data["action_human"].dtype == torch.float32 and highway.data["action_human"].shape == (3, 2)
    for name in SCALAR_FIELDS:
        assert highway.data[name].dtype == torch.float32 and highway.data[name].shape == (3,)
    a.add(**next(stream(0, 1, "minigrid", "discrete")))
    assert (a.size, b.size) == (1, 0)


def test_batch_cat_concatenates_every_field_in_order():
    buf = make_buffer(8, "vector", "continuous")
    raws = list(stream(9, 5, "vector", "continuous"))
    for raw in raws:
        buf.add(**raw)
    rows = [canonical(r, "vector", "continuous") for r in raws]
    first, second = buf.recent(5), buf.recent(2)
    joined = Batch.cat(first, second)
    assert len(joined) == 7
    assert_rows(joined, rows + rows[3:], "vector", "continuous")


@pytest.mark.parametrize("saved_capacity, n_added, capacity", [(5, 7, 8), (10, 5, 5)])
def test_a_state_from_another_capacity_is_refused_or_continues_like_the_reference(saved_capacity, n_added, capacity):
    raws = list(stream(10, n_added + 4, "vector", "continuous"))
    saved = make_buffer(saved_capacity, "vector", "continuous")
    for raw in raws[:n_added]:
        saved.add(**raw)
    buf = make_buffer(capacity, "vector", "continuous")
    try:
        buf.load_state_dict(saved.state_dict())
    except ValueError:
        return  # refusing is fine
    ref = RefBuffer(capacity)
    for raw in raws[n_added - saved.size:n_added]:  # the live transitions, oldest first
        ref.add(canonical(raw, "vector", "continuous"))
    for raw in raws[n_added:]:
        buf.add(**raw)
        ref.add(canonical(raw, "vector", "continuous"))
        assert buf.size == ref.size
        assert_rows(buf.recent(capacity), ref.recent(capacity), "vector", "continuous")
