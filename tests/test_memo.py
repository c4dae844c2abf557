"""``contract.memo.kept``: the least recently asked key goes first, a key asked again is not
made again, and a ``make`` that raises leaves nothing behind."""

from __future__ import annotations

import pytest

from contract.memo import kept


def test_the_least_recently_asked_goes_first_and_a_kept_value_is_not_made_again():
    cache: dict = {}
    made = []

    def make(k):
        return lambda: made.append(k) or k * 10

    assert [kept(cache, k, make(k), 2) for k in (1, 2, 1, 3)] == [10, 20, 10, 30]
    assert made == [1, 2, 3] and list(cache) == [1, 3]  # 2 was the least recent


def test_a_make_that_raises_keeps_nothing():
    cache = {1: 10}

    def broken():
        raise RuntimeError("no")

    with pytest.raises(RuntimeError):
        kept(cache, 2, broken, 2)
    assert cache == {1: 10}
