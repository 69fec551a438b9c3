"""
What a node imports to load a scenario (issue 12/13: start-up CPU of every process).

Every node loads the scenario, which imports every method module and checks every agent
type's observer. ``scipy.stats`` (about 1 s of CPU at import, scipy#22510; filterpy's
Kalman filter and the sojourn laws' cdf pull it in) and ``scipy.signal`` (~0.2 s) are
imported only where they are used: by an agent whose observer runs the ESO, at start-up,
and by whoever evaluates a sojourn law.
"""

from pathlib import Path
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]
HEAVY = ('scipy.stats', 'filterpy', 'scipy.signal')


def _loaded_after(code: str) -> list:
    """Run ``code`` in a fresh interpreter; return which of HEAVY it left loaded."""
    probe = (f'{code}\nimport sys\n'
             f'print(" ".join(m for m in {HEAVY!r} if m in sys.modules))\n')
    out = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                         cwd=REPO, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout.split()


LOAD = ('from ft_formation.core.scenario import load_scenario\n'
        'scenario = load_scenario("params/default.yaml")\n')


@pytest.mark.parametrize('node', ['agent', 'topology_manager', 'fault_injector',
                                  'reference', 'recorder', 'vehicles'])
def test_a_node_that_loads_the_scenario_imports_none_of_them(node):
    assert _loaded_after(f'import ft_formation.nodes.{node}\n' + LOAD) == []


def test_an_eso_agent_makes_its_filter_before_its_first_tick():
    """The default scenario's agents run the ESO: filterpy is loaded by AgentCore."""
    made = LOAD + ('from ft_formation.core.agent import AgentCore\n'
                   'core = AgentCore(scenario, 0, own_vehicle=True)\n'
                   'assert core.observer.name == "eso", core.observer.name\n')
    assert 'filterpy' in _loaded_after(made)


def test_a_sojourn_law_evaluated_imports_scipy_stats():
    """The check can fail: evaluating a law's cdf loads scipy.stats."""
    code = ('from ft_formation.core.switching import Weibull\n'
            'law = Weibull(2.0, 1.5)\n'
            'assert abs(law.mean() - 1.5 * 0.886226925) < 1e-6\n'
            'assert abs(float(law.cdf(1.5)) - (1 - 2.718281828 ** -1)) < 1e-6\n')
    assert _loaded_after(code) == ['scipy.stats']
