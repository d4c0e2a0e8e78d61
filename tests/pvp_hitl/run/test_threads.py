"""pvp_hitl/run/threads.py: one torch thread inside the block, the caller's count after it, even on an error."""

import pytest
import torch

from pvp_hitl.run.threads import one_thread


@pytest.fixture
def two_threads():
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    yield
    torch.set_num_threads(before)


def test_one_thread_inside_and_the_callers_count_restored_after(two_threads):
    with one_thread():
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == 2


def test_the_callers_count_is_restored_when_the_block_raises(two_threads):
    with pytest.raises(RuntimeError, match="boom"), one_thread():
        raise RuntimeError("boom")
    assert torch.get_num_threads() == 2
