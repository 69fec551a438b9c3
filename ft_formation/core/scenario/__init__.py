"""
The scenario loader: one experiment for the ROS run and the offline engine.

:func:`load_scenario` reads a YAML scenario file (``params/README.md``), and
:func:`scenario_from_dict` an already-parsed mapping, into a validated
:class:`Scenario`; the code is in ``load.py``.
"""

from ft_formation.core.scenario.load import (AgentModel, AllocatorConfig, ControllerConfig,
                                             LinkConfig, load_scenario, ObserverConfig,
                                             Scenario, scenario_from_dict, TimeMatrix,
                                             uncertainty_report)

__all__ = ['AgentModel', 'AllocatorConfig', 'ControllerConfig', 'LinkConfig', 'ObserverConfig',
           'Scenario', 'TimeMatrix', 'load_scenario', 'scenario_from_dict',
           'uncertainty_report']
