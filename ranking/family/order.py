"""The order of a plan's fixtures that needs the fewest peg moves (SPEC 6)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise, permutations

import numpy as np

from enumerator.layout import peg_move_count

EXACT_ORDER_LIMIT = 12  # fixtures up to which the peg-move order is exact


@dataclass(frozen=True)
class Order:
    order: tuple[int, ...]
    moves: int  # total SPEC 6 peg moves between consecutive fixtures
    exact: bool

    @property
    def method(self) -> str:
        return "exact" if self.exact else "heuristic (nearest neighbour + 2-opt)"


def order_by_moves(
    keys: Sequence[str],
    shifts: Sequence[int] | None = None,
    exact_limit: int = EXACT_ORDER_LIMIT,
    brute_limit: int = 8,
) -> Order:
    """An order of fixtures minimising the peg moves between consecutive ones (open path).

    ``keys`` the fixtures' layout keys; ``shifts`` their placements ``m``: among orders
    with equally few peg moves, the smallest total placement change ``|m - m'|`` wins
    (two placements of one key need no peg moves in key frames, SPEC 6, but the patterns
    shift on the plates). Up to ``brute_limit`` fixtures every permutation is tried,
    first in the given order (so ties keep it); up to ``exact_limit`` a Held-Karp
    dynamic programme is exact; beyond, nearest neighbour from every start improved by
    2-opt (heuristic; ``Order.exact`` is then False).
    """
    n = len(keys)
    m = list(shifts) if shifts is not None else [0] * n
    moves = np.array([[peg_move_count(a, b) for b in keys] for a in keys], dtype=np.int64)
    big = 1 + 2 * (max(m, default=0) - min(m, default=0)) * max(n, 1)
    cost = moves * big + np.abs(np.subtract.outer(np.array(m), np.array(m)))
    if n <= 1:
        return Order(tuple(range(n)), 0, True)

    def length(seq: Sequence[int]) -> int:
        return int(sum(cost[a, b] for a, b in pairwise(seq)))

    def total(seq: Sequence[int]) -> int:
        return int(sum(moves[a, b] for a, b in pairwise(seq)))

    if n <= brute_limit:
        best = min(permutations(range(n)), key=length)
        return Order(tuple(best), total(best), True)
    if n <= exact_limit:
        cl = cost.tolist()
        full = (1 << n) - 1
        inf = 1 << 62
        dp = [[inf] * n for _ in range(1 << n)]
        for v in range(n):
            dp[1 << v][v] = 0
        for mask in range(1, 1 << n):
            row = dp[mask]
            for v in range(n):
                if row[v] >= inf:
                    continue
                for w in range(n):
                    if not mask >> w & 1:
                        nm = mask | (1 << w)
                        c = row[v] + cl[v][w]
                        if c < dp[nm][w]:
                            dp[nm][w] = c
        last = min(range(n), key=lambda v: dp[full][v])
        seq = [last]
        mask = full
        while mask != (1 << last):
            prev_mask = mask & ~(1 << last)
            prev = next(
                v
                for v in range(n)
                if prev_mask >> v & 1 and dp[prev_mask][v] + cl[v][last] == dp[mask][last]
            )
            seq.append(prev)
            mask, last = prev_mask, prev
        seq.reverse()
        return Order(tuple(seq), total(seq), True)
    best_seq: list[int] | None = None
    for start in range(n):
        seq = [start]
        left = set(range(n)) - {start}
        while left:
            nxt = min(left, key=lambda w: (cost[seq[-1], w], w))
            seq.append(nxt)
            left.remove(nxt)
        improved = True
        while improved:
            improved = False
            for i in range(1, n - 1):
                for j in range(i + 1, n):
                    cand = seq[:i] + seq[i : j + 1][::-1] + seq[j + 1 :]
                    if length(cand) < length(seq):
                        seq, improved = cand, True
        if best_seq is None or length(seq) < length(best_seq):
            best_seq = seq
    assert best_seq is not None
    return Order(tuple(best_seq), total(best_seq), False)
