"""bench/bench_common.py: percentiles and tables."""

import numpy as np


def test_stats_us_matches_numpy(bench_module):
    """Percentiles are numpy's, converted from seconds to microseconds."""
    rng = np.random.default_rng(3)
    samples = rng.uniform(1e-6, 1e-3, 501)
    s = bench_module('bench_common').stats_us(samples)
    assert s['p50'] == np.percentile(samples * 1e6, 50)
    assert s['p99'] == np.percentile(samples * 1e6, 99)
    assert s['max'] == samples.max() * 1e6 and s['n'] == 501


def test_markdown_table_shape(bench_module):
    """Header, separator and one line per row, floats at 4 significant digits."""
    text = bench_module('bench_common').markdown_table(('a', 'b'), [(1, 0.123456), ('x', 2.0)])
    assert text.splitlines() == ['| a | b |', '|---|---|', '| 1 | 0.1235 |', '| x | 2 |']
