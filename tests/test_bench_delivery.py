"""bench/bench_delivery.py runs on its tiny input."""


def test_quick_run_measures_every_reader_count_and_loses_nothing(run_bench):
    """One row per reader count, positive CPU figures, no message lost (reliable QoS), and a
    publish to 8 readers costs the writer less per reader than a publish to 1."""
    out = run_bench('bench_delivery.py', '--quick')
    rows = {}
    for line in out.splitlines():
        cells = [c.strip() for c in line.split('|')[1:-1]]
        if len(cells) == 5 and cells[0].isdigit():
            rows[int(cells[0])] = [float(c) for c in cells[1:]]
    assert set(rows) == {1, 4, 8}
    for publish_us, _per_reader_us, reader_us, lost in rows.values():
        assert publish_us > 0 and reader_us > 0 and lost == 0
    assert rows[8][1] < rows[1][1]
