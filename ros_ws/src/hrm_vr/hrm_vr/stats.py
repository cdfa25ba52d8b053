"""Wall-time cost bookkeeping for /diagnostics (median, p99, max of one diagnostics window)."""

from __future__ import annotations


class WallCosts:
    """Costs (wall seconds) collected since the last report."""

    def __init__(self) -> None:
        self._costs_s: list[float] = []

    def add(self, cost_s: float) -> None:
        self._costs_s.append(cost_s)

    def take(self, prefix: str) -> dict[str, str]:
        """`<prefix>_p50_ms`, `_p99_ms`, `_max_ms` of the window; the next window starts."""
        costs = sorted(self._costs_s)
        self._costs_s.clear()
        if not costs:
            return {f'{prefix}_p50_ms': 'n/a'}
        return {
            f'{prefix}_p50_ms': f'{costs[len(costs) // 2] * 1e3:.2f}',
            f'{prefix}_p99_ms': f'{costs[int(0.99 * (len(costs) - 1))] * 1e3:.2f}',
            f'{prefix}_max_ms': f'{costs[-1] * 1e3:.2f}',
        }
