"""Replay buffers (paper §4.1, Fig. 2): preallocated torch tensors holding every field of a
shared-control transition, and the balanced sampler of PVP.

A transition stores ``s, s', a_n, a_h, a`` (the behaviour action), ``done`` (termination only:
a time-limit truncation is not a terminal state), ``intervene``, ``takeover_start``, the task
``reward`` and the safety ``cost`` (read only by the variants that use them: the RL baselines and
SAC-Lag). The novice buffer B_n holds the steps without
takeover; the human buffer B_h the steps with takeover, including its first step.

Layout (for speed and memory; what goes in comes out bit for bit):

* the action and scalar fields of a dtype share one ``(capacity, width)`` tensor, so a batch is one
  gather per dtype; ``data[field]`` is a view of its columns;
* observations are stored once: consecutive transitions of an episode share ``s'_t = s_{t+1}``, so
  ``s`` and ``s'`` of a transition are two references into one observation store, and only an
  ``s'`` that the next stored transition does not start from (episode ends, the other buffer took
  the next step) takes a slot of its own. A highway transition costs ~190 bytes instead of ~320;
* the storage is allocated with ``torch.empty``: untouched memory is never committed by the OS, so
  a buffer costs memory for what it holds, not for its capacity (the two buffers of the balanced
  pair hold the run's steps between them).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import gymnasium as gym
import numpy as np
import torch

_OBS_FIELDS = ("obs", "next_obs")
_ACTION_FIELDS = ("action_novice", "action_human", "action")
_SCALAR_FIELDS = ("reward", "done", "intervene", "takeover_start", "cost")


@dataclass
class Batch:
    """A batch of transitions; every field is a tensor with the batch dimension first."""

    obs: torch.Tensor
    next_obs: torch.Tensor
    action_novice: torch.Tensor
    action_human: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    done: torch.Tensor
    intervene: torch.Tensor
    takeover_start: torch.Tensor
    cost: torch.Tensor | None = None  # the task's safety cost (None in hand-made batches that need none)

    @staticmethod
    def cat(a: Batch, b: Batch) -> Batch:
        parts = [(getattr(a, f.name), getattr(b, f.name)) for f in fields(Batch)]
        return Batch(*(None if x is None or y is None else torch.cat([x, y]) for x, y in parts))

    def __len__(self) -> int:
        return self.obs.shape[0]

    def to(self, device: torch.device) -> Batch:
        """The batch on ``device`` (itself when it is there already: buffers live on the CPU)."""
        if self.obs.device == device:
            return self
        return Batch(*(None if x is None else x.to(device, non_blocking=True) for x in
                       (getattr(self, f.name) for f in fields(Batch))))


class ReplayBuffer:
    """A ring buffer of transitions in preallocated tensors.

    Args:
        capacity: maximum number of transitions (the oldest are overwritten).
        obs_shape, obs_dtype: shape and dtype of one observation (uint8 MiniGrid maps stay uint8).
        action_shape, action_dtype: ``()`` and int64 for discrete actions, ``(k,)`` float32 otherwise.

    ``data`` maps each action and scalar field to its ``(capacity, ...)`` tensor (a view; the first
    ``size`` rows are filled); observations live in the shared store described in the module doc.
    """

    def __init__(
        self,
        capacity: int,
        obs_shape: tuple[int, ...],
        obs_dtype: torch.dtype,
        action_shape: tuple[int, ...],
        action_dtype: torch.dtype,
    ) -> None:
        if capacity <= 0:
            raise ValueError(f"buffer capacity must be positive, got {capacity}")
        self.capacity = capacity
        self.size = 0
        self.pos = 0
        self.obs_shape, self.obs_dtype = tuple(obs_shape), obs_dtype
        # Columns of the packed field tensors, one tensor per dtype: (dtype, field) -> column slice.
        k = int(np.prod(action_shape))
        layout: dict[torch.dtype, list[tuple[str, int, tuple[int, ...]]]] = {}
        for name in _ACTION_FIELDS:
            layout.setdefault(action_dtype, []).append((name, k, tuple(action_shape)))
        for name in _SCALAR_FIELDS:
            layout.setdefault(torch.float32, []).append((name, 1, ()))
        self._groups: list[torch.Tensor] = []
        self._columns: dict[str, tuple[int, int, int, tuple[int, ...]]] = {}  # field -> group, start, width, shape
        for dtype, cols in layout.items():
            start = 0
            for name, width, shape in cols:
                self._columns[name] = (len(self._groups), start, width, shape)
                start += width
            self._groups.append(torch.empty((capacity, start), dtype=dtype))
        self.data: dict[str, torch.Tensor] = {name: self._column(self._groups, name) for name in self._columns}
        # Observation store: a ring of capacity + 1 slots (s of every live transition, and s' of the
        # newest), then capacity overflow slots for the s' that no later transition starts from.
        self._store = torch.empty((2 * capacity + 1, *obs_shape), dtype=obs_dtype)
        self._refs = torch.empty((capacity, 2), dtype=torch.int64)  # store rows of (s, s') per transition
        self._head = 0  # ring slot of the newest transition's s' (where the next transition's s goes)
        self._overflow = 0  # next overflow slot, cycling
        # numpy views of the same memory: writing one transition is then a few memcpy's
        self._np = {k: v.numpy() for k, v in self.data.items()}
        self._store_np, self._refs_np = self._store.numpy(), self._refs.numpy()

    def _column(self, groups: list[torch.Tensor], name: str) -> torch.Tensor:
        """The view of field ``name`` in the packed tensors ``groups`` (rows: transitions)."""
        g, start, width, shape = self._columns[name]
        col = groups[g][:, start:start + width]
        return col.squeeze(1) if shape == () else col

    def add(self, **transition: Any) -> None:
        """Store one transition (keyword per field of :class:`Batch`; a missing ``cost`` is 0)."""
        transition.setdefault("cost", 0.0)
        i, ring = self.pos, self.capacity + 1
        for key, array in self._np.items():
            array[i] = transition[key]
        head = self._head
        obs = np.asarray(transition["obs"], dtype=self._store_np.dtype)
        if self.size == 0 or obs.tobytes() != self._store_np[head].tobytes():  # bitwise: -0.0 is not 0.0
            if self.size:  # the previous transition's s' is not this s: move it to an overflow slot
                slot = ring + self._overflow
                self._store_np[slot] = self._store_np[head]
                self._refs_np[(i - 1) % self.capacity, 1] = slot
                self._overflow = (self._overflow + 1) % self.capacity
            self._store_np[head] = obs
        self._head = (head + 1) % ring
        self._store_np[self._head] = transition["next_obs"]
        self._refs_np[i] = head, self._head
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def _batch(self, observations: torch.Tensor, groups: list[torch.Tensor]) -> Batch:
        """A Batch from the gathered (s; s') rows and packed field rows (views, no copies)."""
        n = len(observations) // 2
        cols = {name: self._column(groups, name) for name in self._columns}
        return Batch(obs=observations[:n], next_obs=observations[n:], **cols)

    def _gather(self, idx: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """The (s; s') rows and the packed field rows of the transitions at ``idx``."""
        refs = self._refs.index_select(0, idx).t().reshape(-1)  # all s, then all s'
        return self._store.index_select(0, refs), [g.index_select(0, idx) for g in self._groups]

    def _indices(self, n: int, generator: torch.Generator) -> torch.Tensor:
        return torch.randint(0, self.size, (n,), generator=generator)

    def sample(self, n: int, generator: torch.Generator) -> Batch:
        """``n`` transitions drawn uniformly with replacement."""
        return self._batch(*self._gather(self._indices(n, generator)))

    def recent(self, n: int) -> Batch:
        """The last ``min(n, size)`` transitions (for diagnostics such as the proxy Q values)."""
        n = min(n, self.size)
        idx = (torch.arange(self.pos - n, self.pos) % self.capacity).long()
        return self._batch(*self._gather(idx))

    def state_dict(self) -> dict[str, Any]:
        """The filled part, for a checkpoint: every field (``obs`` and ``next_obs`` included) by slot."""
        filled = torch.arange(self.size)
        observations, groups = self._gather(filled)
        batch = self._batch(observations, groups)
        return {"size": self.size, "pos": self.pos,
                **{f.name: getattr(batch, f.name).clone(memory_format=torch.contiguous_format) for f in fields(Batch)}}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        size, pos = int(state["size"]), int(state["pos"])
        if size > self.capacity:
            raise ValueError(f"checkpoint buffer holds {size} transitions, more than the capacity {self.capacity}")
        if "cost" not in state:  # a checkpoint written before the cost field: its transitions cost 0
            state = {**state, "cost": torch.zeros(size)}
        if not ((pos == size < self.capacity) or (size == self.capacity and 0 <= pos < size)):
            # written by a buffer of another capacity (a run extended to more steps): its oldest transition
            # sits at ``pos`` (or 0 if it never filled); lay the transitions out oldest first, as a buffer
            # of this capacity that had received them would
            if not (0 <= pos <= size):
                raise ValueError(f"checkpoint buffer position {pos} is outside its {size} transitions")
            order = (torch.arange(size) + (pos if pos < size else 0)) % max(size, 1)
            state = {**state, **{k: state[k][order] for k in (*_OBS_FIELDS, *self.data)}}
            pos = size % self.capacity
        for key in (*_OBS_FIELDS, *self.data):
            expected = self.obs_shape if key in _OBS_FIELDS else tuple(self.data[key].shape[1:])
            if tuple(state[key].shape[1:]) != expected:
                raise ValueError(f"checkpoint buffer field {key!r} has shape {tuple(state[key].shape[1:])}, "
                                 f"expected {expected}")
        for key, tensor in self.data.items():
            tensor[:size] = state[key]
        # Rebuild the observation store as if the transitions had been added oldest first.
        order = (torch.arange(size) + pos) % self.capacity if size == self.capacity else torch.arange(size)
        obs, nxt = state["obs"][order].to(self.obs_dtype), state["next_obs"][order].to(self.obs_dtype)
        ring = self.capacity + 1
        chained = torch.zeros(size, dtype=torch.bool)
        if size > 1:
            same = nxt[:-1].reshape(size - 1, -1).view(torch.uint8) == obs[1:].reshape(size - 1, -1).view(torch.uint8)
            chained[:-1] = same.all(dim=1)  # bitwise, as in add()
        if size:
            chained[-1] = True  # the newest transition's s' sits in the ring, after its s
        broken = (~chained).nonzero().squeeze(1)
        self._store[:size] = obs
        if size:
            self._store[size] = nxt[-1]
        self._store[ring:ring + len(broken)] = nxt[broken]
        next_ref = torch.arange(1, size + 1)
        next_ref[broken] = ring + torch.arange(len(broken))
        self._refs[order] = torch.stack([torch.arange(size), next_ref], dim=1)
        self._head = size % ring
        self._overflow = len(broken) % self.capacity
        self.size, self.pos = size, pos

    @property
    def nbytes(self) -> int:
        """Bytes allocated (the memory actually committed grows with what the buffer holds)."""
        return sum(t.numel() * t.element_size() for t in (*self._groups, self._store, self._refs))


class BalancedSampler:
    """Draws N/2 from the human buffer and N/2 from the novice buffer (paper §4.1).

    While one buffer holds fewer than N/2 transitions the whole batch comes from the other one;
    with neither large enough :meth:`sample` returns None (no update yet). With ``balanced=False``
    there is one buffer and sampling is uniform over all data ("PVP w/o BB"); with
    ``use_novice=False`` only the human buffer is kept ("PVP w/o NB").
    """

    def __init__(self, make_buffer: Any, *, balanced: bool = True, use_novice: bool = True) -> None:
        self.balanced = balanced and use_novice
        self.use_novice = use_novice
        self.human = make_buffer()
        self.novice = make_buffer() if self.balanced else self.human

    def add(self, **transition: Any) -> None:
        if transition["intervene"]:
            self.human.add(**transition)
        elif self.use_novice:
            self.novice.add(**transition)

    def sample(self, n: int, generator: torch.Generator) -> Batch | None:
        half = n // 2
        need = max(half, 1)  # a batch of one still needs a transition
        if not self.balanced:
            return self.human.sample(n, generator) if self.human.size >= need else None
        h_ok, n_ok = self.human.size >= need, self.novice.size >= need
        if h_ok and n_ok:  # novice rows first, then human rows; one gather per buffer and field group
            idx_n = self.novice._indices(n - half, generator)
            idx_h = self.human._indices(half, generator)
            (obs_n, groups_n), (obs_h, groups_h) = self.novice._gather(idx_n), self.human._gather(idx_h)
            m, k = len(idx_n), len(idx_h)  # (s; s') halves: [s_n, s_h, s'_n, s'_h]
            observations = torch.cat([obs_n[:m], obs_h[:k], obs_n[m:], obs_h[k:]])
            return self.human._batch(observations, [torch.cat(p) for p in zip(groups_n, groups_h, strict=True)])
        if h_ok:
            return self.human.sample(n, generator)
        if n_ok:
            return self.novice.sample(n, generator)
        return None

    def state_dict(self) -> dict[str, Any]:
        state = {"human": self.human.state_dict()}
        if self.balanced:
            state["novice"] = self.novice.state_dict()
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.human.load_state_dict(state["human"])
        if self.balanced:
            self.novice.load_state_dict(state["novice"])

    @property
    def size(self) -> int:
        return self.human.size + (self.novice.size if self.balanced else 0)


def buffer_factory(capacity: int, obs_space: Any, action_space: Any):
    """A zero-argument factory of :class:`ReplayBuffer` matching the spaces."""
    obs_dtype = torch.uint8 if obs_space.dtype == np.uint8 else torch.float32
    if isinstance(action_space, gym.spaces.Discrete):
        act_shape, act_dtype = (), torch.int64
    else:
        act_shape, act_dtype = tuple(action_space.shape), torch.float32
    return lambda: ReplayBuffer(capacity, tuple(obs_space.shape), obs_dtype, act_shape, act_dtype)
