"""
The scenario loader: one experiment for the ROS run and the offline engine.

:func:`load_scenario` reads a YAML scenario file (``params/README.md``), and
:func:`scenario_from_dict` an already-parsed mapping, into a validated
:class:`Scenario`. The package has one module per idea: ``model`` (the records),
``team`` (``agents``, ``formation``), ``topology`` (``graphs``, ``switching``),
``links``, ``faults`` (faults and the effectiveness vertices), ``methods`` (the method
sections, dispatched through ``core/registry.py``) and ``load`` (the entry points).
"""

from ft_formation.core.controllers.base import ControllerConfig
from ft_formation.core.scenario.load import load_scenario, scenario_from_dict
from ft_formation.core.scenario.model import (AllocatorConfig, LinkConfig, ObserverConfig,
                                              Scenario)
from ft_formation.core.vehicles.linear import AgentModel, TimeMatrix, uncertainty_report

__all__ = ['AgentModel', 'AllocatorConfig', 'ControllerConfig', 'LinkConfig', 'ObserverConfig',
           'Scenario', 'TimeMatrix', 'load_scenario', 'scenario_from_dict',
           'uncertainty_report']
