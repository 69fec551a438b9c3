"""
Seed 002's errata as the report computes them (``studies/li2025/errata.py``).

Checks with their failing cases: the restored Laplacian is notes_002's matrix and brings
the followers to the leader, the printed one (no minus signs) does not; ``W`` printed as
a sum gives a failing actuator more than half the effort, the restored one less; the ten
printed failure entries outside [0, 1] are found and each is refused as printed and
accepted clipped; the table's rows are all two-cell rows.
"""

from ft_formation.core.allocators.fault_weighted_qp import weighted_pseudo_inverse
from ft_formation.core.faults import fault_from_spec, FaultSpecError
from ft_formation.studies.li2025.errata import errata_rows, followers_laplacian, printed_entries
import numpy as np
import pytest
from test_li2025_team_spectrum import NOTES_LAPLACIAN


def test_the_restored_laplacian_agrees_and_the_printed_one_does_not():
    L, pin = followers_laplacian()
    assert np.array_equal(L, NOTES_LAPLACIAN)
    assert np.array_equal(np.diag(pin), [1, 0, 0, 1, 0, 0, 1, 0, 0])
    ones = np.ones(9)
    assert np.allclose(np.linalg.solve(L + pin, pin @ ones), 1.0, atol=1e-12)
    printed = np.linalg.solve(np.abs(L) + pin, pin @ ones)
    assert np.abs(printed - 1.0).min() > 0.5


def test_w_printed_as_a_sum_favours_the_failing_actuator():
    C = np.hstack([np.eye(3), np.eye(3)])
    rho = np.r_[0.0, 0.5, 1.0, 0.0, 0.0, 0.0]
    restored = weighted_pseudo_inverse(C, 1.001 - rho)
    printed = weighted_pseudo_inverse(C, 1.001 + rho)
    assert restored[1, 1] < 0.5 < printed[1, 1]
    assert restored[2, 2] < 1e-2 and printed[2, 2] > 0.6


def test_the_printed_entries_outside_the_range_are_refused_and_clipped_accepted():
    entries = printed_entries()
    assert len(entries) == 10
    assert sum(case == 1 for case, *_ in entries) == 5
    for case, agent, ch, text in entries:
        with pytest.raises(FaultSpecError):
            fault_from_spec({'agent': agent, 'channel': ch, 'type': 'failure',
                             'value': text, 'start': 5.0}, 3)
        fault_from_spec({'agent': agent, 'channel': ch, 'type': 'failure',
                         'value': f'clip({text}, 0, 1)', 'start': 5.0}, 3)


def test_the_table_rows_are_computed_two_cell_rows():
    rows = errata_rows()
    assert rows[:2] == ['| check | value |', '|---|---|']
    assert all(r.startswith('| ') and r.endswith(' |') for r in rows[2:])
    assert all(r.count(' | ') == 1 for r in rows[2:]), [r for r in rows if r.count(' | ') != 1]
    text = '\n'.join(rows)
    assert '; accepted;' not in text and text.count('; refused: ') == 10
    assert '515, 1.28e+05, 8.74e+06, 9.36e+08' in text
    assert '[6 6 6 8 8 8 6 6 6]' in text
