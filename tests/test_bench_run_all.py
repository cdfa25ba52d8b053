"""bench/run_all.py writes a results document."""


def test_quick_memory_section_written(tmp_path, run_bench):
    """A quick run of one section writes the machine, versions and that section only (the
    cheapest one: every section's own quick run is tested in its own file)."""
    out_path = tmp_path / 'RESULTS.md'
    run_bench('run_all.py', '--quick', '--only', 'memory', '--out', str(out_path))
    text = out_path.read_text()
    assert text.startswith('# Benchmark results')
    assert '- CPU: ' in text and 'pin-pink ' in text
    assert '### Memory (peak RSS)' in text and '### Planner step cost' not in text
    assert '(memory: ' in text and 'Total benchmark wall time: ' in text
