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


def test_sections_not_run_are_kept_with_their_date(bench_module):
    """A section an earlier run measured and this run does not redo stays, dated; one this run
    redoes is not kept."""
    previous = (
        '# Benchmark results\n\nDate: 2026-01-02T03:04:05+00:00\n\n'
        '<!-- section: network -->\n### Split hosts\n\n| a |\n<!-- /section -->\n\n'
        '<!-- section: memory -->\n### Memory\n<!-- /section -->\n'
    )
    kept = bench_module('run_all').kept_sections(previous, ('memory',))
    assert kept == {
        'network': '### Split hosts\n\n| a |\n\n'
        '(kept from the results of 2026-01-02T03:04:05+00:00)'
    }
    again = previous.replace('### Split hosts\n\n| a |', kept['network']).replace(
        'Date: 2026-01-02', 'Date: 2026-05-06'
    )
    assert bench_module('run_all').kept_sections(again, ('memory',)) == kept  # dated once
