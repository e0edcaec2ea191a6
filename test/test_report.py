"""test/benchmarks/report.py: the table flags a regression, and says what each row is."""

import importlib.util
from pathlib import Path

import pytest

SPEC = importlib.util.spec_from_file_location(
    'report', Path(__file__).resolve().parent / 'benchmarks' / 'report.py')
report = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(report)


def _row(value, baseline, better='lower', **kw):
    return {'key': 'k', 'label': 'a row', 'value': value, 'unit': 's', 'baseline': baseline,
            'better': better, **kw}


@pytest.mark.parametrize('value, better, flagged', [
    (1.65, 'lower', True),    # the paper run's 1.65x would have shown
    (1.11, 'lower', True),
    (1.09, 'lower', False),
    (0.50, 'lower', False),
    (0.89, 'higher', True),   # a fraction docked 11 % below its baseline's
    (0.92, 'higher', False),
    (1.50, 'higher', False),
])
def test_a_ratio_more_than_ten_percent_the_worse_way_is_flagged(value, better, flagged):
    assert report.regressed(_row(value, 1.0, better)) is flagged


def test_a_row_without_a_baseline_is_never_flagged():
    assert report.ratio(_row(2.0, None)) is None
    assert report.regressed(_row(2.0, None)) is False
    assert report.regressed(_row(2.0, 0.0)) is False
    assert report.regressed(_row(7.6, 1.0, better=None)) is False  # a reference, a floor


def _table(records, ran):
    return '\n'.join(report.table(records, ran))


def test_the_table_says_regressed_against_a_tree_and_worse_against_an_alternative():
    tree = next(b for b in report.BENCHES if b.baseline)
    own = next(b for b in report.BENCHES if not b.baseline)
    records = {tree.key: {'command': 'python x.py --other BASELINE', 'rows': [
                   _row(1.65, 1.0, label='the tree row', target='at most 1.0x', met=False)]},
               own.key: {'command': 'python y.py', 'rows': [
                   _row(1.2, 1.0, label='the own row', detail='seed 1')]}}
    text = _table(records, {tree.key, own.key})
    lines = {line.split('|')[2].strip(): line for line in text.splitlines()[2:]}
    assert '**1.65x regressed**' in lines['the tree row']
    assert '**not met**' in lines['the tree row']
    assert f'`{tree.baseline}` tree' in lines['the tree row']
    assert '**1.20x worse**' in lines['the own row']
    assert 'regressed' not in lines['the own row']
    assert '<br>seed 1' in lines['the own row']
    assert '`python y.py`' in lines['the own row']


def test_a_stored_row_is_marked_and_a_failed_benchmark_says_so():
    a, b = report.BENCHES[0], report.BENCHES[1]
    records = {a.key: {'command': 'python a.py', 'rows': [_row(1.0, 1.0, label='kept')]},
               b.key: {'command': 'python b.py', 'error': 'exit 1: boom'}}
    text = _table(records, {b.key})
    assert '| kept † |' in text
    assert f'| {b.key} | **failed**: exit 1: boom |' in text
