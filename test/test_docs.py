"""The docs: the generated ones current, the README short and true, no history."""

from pathlib import Path
import re
import runpy

ROOT = Path(__file__).resolve().parent.parent


def test_parameters_reference_is_current():
    """docs/parameters.md is what scripts/parameters_md.py writes from the metadata now."""
    gen = runpy.run_path(str(ROOT / 'scripts' / 'parameters_md.py'), run_name='docs')
    want = gen['markdown']()
    have = (ROOT / 'docs' / 'parameters.md').read_text()
    assert have == want, ('docs/parameters.md is stale: run '
                          'python scripts/parameters_md.py --write')


HISTORY = re.compile(r'session [0-9]|autogroup|load [0-9]', re.IGNORECASE)


def _user_docs():
    """Return the user-facing docs: README, CONTRIBUTING and docs/*.md."""
    return [ROOT / 'README.md', ROOT / 'CONTRIBUTING.md', *sorted((ROOT / 'docs').glob('*.md'))]


def test_readme_is_short_and_links_what_exists():
    """README.md has at most 200 lines, and every local link and image it names exists."""
    text = (ROOT / 'README.md').read_text()
    assert len(text.splitlines()) <= 200
    targets = re.findall(r'\]\(([^)#\s]+)', text)
    assert 'docs/fig4.png' in targets
    missing = [t for t in targets if '://' not in t and not (ROOT / t).exists()]
    assert not missing, f'README links to missing files: {missing}'


def test_user_docs_keep_no_history():
    """No session, machine load or scheduling command in README, CONTRIBUTING or docs/."""
    hits = [f'{p.name}:{n}: {line.strip()[:80]}' for p in _user_docs()
            for n, line in enumerate(p.read_text().splitlines(), 1) if HISTORY.search(line)]
    assert not hits, 'history in the docs:\n' + '\n'.join(hits)


def _report():
    return runpy.run_path(str(ROOT / 'test' / 'benchmarks' / 'report.py'), run_name='docs')


def test_readme_results_are_the_stored_rows_of_the_benchmarks_page():
    """The README's results table is what report.py writes from the stored results."""
    report = _report()
    text = (ROOT / 'README.md').read_text()
    section = text.split('## Results at a glance', 1)[1].split('\n## ', 1)[0]
    have = section.split(report['README_BEGIN'], 1)[1].split(report['README_END'], 1)[0]
    want = report['readme_table'](report['stored']())
    assert have.strip().splitlines() == want, ('the README results are stale: run '
                                               'python test/benchmarks/report.py --stored')
    assert 1 <= len(want) - 2 <= 8  # at most 8 rows below the header
    bench = (ROOT / 'docs' / 'benchmarks.md').read_text()
    labels = {cells.split('|')[2].strip().rstrip(' †') for cells in bench.splitlines()
              if cells.startswith('| ') and cells.count('|') > 3}
    for line in want[2:]:
        label = line.split('|')[1].strip()
        assert label in labels, f'README results row {label!r} is not in docs/benchmarks.md'


def test_the_benchmarks_page_is_the_stored_results():
    """Every row of the stored results is in docs/benchmarks.md, with its value."""
    report = _report()
    bench = (ROOT / 'docs' / 'benchmarks.md').read_text()
    table = '\n'.join(report['table'](report['stored'](), set()))
    rows = [line.replace(' † |', ' |') for line in table.splitlines()[2:]]
    page = {line.replace(' † |', ' |') for line in bench.splitlines()}
    stale = [line[:120] for line in rows if line not in page]
    assert not stale, ('docs/benchmarks.md is stale: run python test/benchmarks/report.py '
                       '--stored\n' + '\n'.join(stale))


def test_the_readme_test_command_is_what_ci_runs():
    """.ci/run runs scripts/test.sh, the README's test command, and the README says so."""
    readme = (ROOT / 'README.md').read_text()
    ci = (ROOT / '.ci' / 'run').read_text()
    assert 'bash scripts/test.sh' in readme
    assert re.search(r'^bash scripts/test\.sh$', ci, re.MULTILINE)
