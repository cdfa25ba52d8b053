"""bench/run_all.py writes a results document."""


def test_quick_step_section_written(tmp_path, run_bench):
    """A quick run of one section writes the machine, versions and that section."""
    out_path = tmp_path / 'RESULTS.md'
    run_bench('run_all.py', '--quick', '--only', 'step', '--out', str(out_path))
    text = out_path.read_text()
    assert text.startswith('# Benchmark results')
    assert '- CPU: ' in text and 'pin-pink ' in text
    assert '### Planner step cost' in text and '### Peers' not in text
