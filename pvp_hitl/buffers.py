"""Replay buffers (paper §4.1, Fig. 2): preallocated torch tensors holding every field of a
shared-control transition, and the balanced sampler of PVP.

A transition stores ``s, s', a_n, a_h, a`` (the behaviour action), ``done`` (termination only:
a time-limit truncation is not a terminal state), ``intervene``, ``takeover_start`` and the task
``reward`` (read only by the variants that use it). The novice buffer B_n holds the steps without
takeover; the human buffer B_h the steps with takeover, including its first step.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import torch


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

    @staticmethod
    def cat(a: Batch, b: Batch) -> Batch:
        return Batch(*(torch.cat([getattr(a, f.name), getattr(b, f.name)]) for f in fields(Batch)))

    def __len__(self) -> int:
        return self.obs.shape[0]


class ReplayBuffer:
    """A ring buffer of transitions in preallocated tensors.

    Args:
        capacity: maximum number of transitions (the oldest are overwritten).
        obs_shape, obs_dtype: shape and dtype of one observation (uint8 MiniGrid maps stay uint8).
        action_shape, action_dtype: ``()`` and int64 for discrete actions, ``(k,)`` float32 otherwise.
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
        self.data: dict[str, torch.Tensor] = {
            "obs": torch.zeros((capacity, *obs_shape), dtype=obs_dtype),
            "next_obs": torch.zeros((capacity, *obs_shape), dtype=obs_dtype),
            "action_novice": torch.zeros((capacity, *action_shape), dtype=action_dtype),
            "action_human": torch.zeros((capacity, *action_shape), dtype=action_dtype),
            "action": torch.zeros((capacity, *action_shape), dtype=action_dtype),
            "reward": torch.zeros(capacity, dtype=torch.float32),
            "done": torch.zeros(capacity, dtype=torch.float32),
            "intervene": torch.zeros(capacity, dtype=torch.float32),
            "takeover_start": torch.zeros(capacity, dtype=torch.float32),
        }
        # numpy views of the same memory: writing one transition is then a few memcpy's
        self._np = {k: v.numpy() for k, v in self.data.items()}

    def add(self, **transition: Any) -> None:
        """Store one transition (keyword per field of :class:`Batch`)."""
        i = self.pos
        for key, array in self._np.items():
            array[i] = transition[key]
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, n: int, generator: torch.Generator) -> Batch:
        """``n`` transitions drawn uniformly with replacement."""
        idx = torch.randint(0, self.size, (n,), generator=generator)
        return Batch(**{k: v[idx] for k, v in self.data.items()})

    def recent(self, n: int) -> Batch:
        """The last ``min(n, size)`` transitions (for diagnostics such as the proxy Q values)."""
        n = min(n, self.size)
        idx = (torch.arange(self.pos - n, self.pos) % self.capacity).long()
        return Batch(**{k: v[idx] for k, v in self.data.items()})

    def state_dict(self) -> dict[str, Any]:
        """The filled part, for a checkpoint."""
        return {"size": self.size, "pos": self.pos, **{k: v[: self.size].clone() for k, v in self.data.items()}}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        size = int(state["size"])
        if size > self.capacity:
            raise ValueError(f"checkpoint buffer holds {size} transitions, more than the capacity {self.capacity}")
        for key, tensor in self.data.items():
            if state[key].shape[1:] != tensor.shape[1:]:
                raise ValueError(f"checkpoint buffer field {key!r} has shape {tuple(state[key].shape[1:])}, "
                                 f"expected {tuple(tensor.shape[1:])}")
            tensor[:size] = state[key]
        self.size, self.pos = size, int(state["pos"])

    @property
    def nbytes(self) -> int:
        return sum(v.numel() * v.element_size() for v in self.data.values())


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
        if not self.balanced:
            return self.human.sample(n, generator) if self.human.size >= half else None
        h_ok, n_ok = self.human.size >= half, self.novice.size >= half
        if h_ok and n_ok:
            return Batch.cat(self.novice.sample(n - half, generator), self.human.sample(half, generator))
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
    if hasattr(action_space, "n"):
        act_shape, act_dtype = (), torch.int64
    else:
        act_shape, act_dtype = tuple(action_space.shape), torch.float32
    return lambda: ReplayBuffer(capacity, tuple(obs_space.shape), obs_dtype, act_shape, act_dtype)
